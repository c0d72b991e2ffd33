// SPDX-License-Identifier: MIT
#pragma once
// What carries a device link's frames (the protocol of protocol.hpp) between the emulator and
// the server or shard its devices are enrolled in: a WebSocket to /ws/device, or the link's
// two topics through the broker's MQTT listener (docs/scale-out.md, "Devices over MQTT").

#include <memory>
#include <optional>
#include <string>

#include "packetgrid/net/endpoint.hpp"
#include "packetgrid/net/mqtt_client.hpp"

namespace packetgrid::net {

class DeviceTransport {
  public:
    virtual ~DeviceTransport() = default;
    /// Sends one frame; throws core::IoError once the link is broken.
    virtual void send(const std::string& frame, double timeout_s) = 0;
    /// The next frame, or nullopt after `timeout_s` with none (a WebSocket is then given up).
    /// Throws core::IoError when the link broke, or when its shard says it started again
    /// (a link through the broker outlives its shard; the shard's word is what a broken
    /// WebSocket says directly).
    virtual std::optional<std::string> receive(double timeout_s) = 0;
    /// Closes politely, ignoring errors.
    virtual void close() = 0;
};

/// A WebSocket to `server`'s /ws/device (wss with its CA); throws core::IoError naming the
/// address when it cannot be opened within `timeout_s`.
std::unique_ptr<DeviceTransport> connect_device_websocket(const Endpoint& server, double timeout_s);

/// Link `client` of shard `shard` of `vpp` through the broker: subscribed to its down topic
/// and to the shard's online topic before it returns. Throws core::IoError naming the broker.
std::unique_ptr<DeviceTransport> connect_device_mqtt(MqttOptions options,
                                                     const std::string& vpp,
                                                     int shard,
                                                     const std::string& client);

}  // namespace packetgrid::net
