// SPDX-License-Identifier: MIT
#pragma once

// An MQTT 3.1.1 client (Debian's libmosquitto) for devices that reach their shard through the
// broker (docs/scale-out.md, "Devices over MQTT"): QoS 0 publishes on the device's up topic,
// its down topic's messages queued for receive(). libmosquitto runs its network loop on its
// own thread; the queue is the only thing it shares with the caller.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::net {

struct MqttOptions {
    std::string host = "127.0.0.1";
    std::uint16_t port = 1883;
    /// The client id the broker knows the session by (unique per connection).
    std::string client_id = "packetgrid";
    /// How long the connection and a subscription may take, s.
    double timeout_s = 5.0;
    /// The credential the broker checks at CONNECT (empty: none). A device's own: its id and
    /// its token (docs/security.md, "The broker").
    std::string username, password;
};

/// "mqtt://host:port", as errors name the broker.
std::string mqtt_url(const MqttOptions& o);

class MqttClient {
  public:
    /// Connects; throws core::IoError naming mqtt_url() if the broker does not accept the
    /// connection within the timeout.
    explicit MqttClient(const MqttOptions& options);
    ~MqttClient();
    MqttClient(const MqttClient&) = delete;
    MqttClient& operator=(const MqttClient&) = delete;

    /// Subscribes (QoS 0) and waits for the broker's acknowledgement, so that nothing
    /// published to the topic afterwards is missed. Throws core::IoError, also when the
    /// broker refuses the subscription (a topic the credential does not allow).
    void subscribe(const std::string& topic);
    /// Publishes at QoS 0 (at most once, in order per client). Throws core::IoError once
    /// the connection is lost.
    void publish(const std::string& topic, std::string_view payload);
    /// The oldest message received on a subscription, waiting up to timeout_s; nullopt if
    /// none came (or the connection is lost). `topic`, if given, gets the message's topic.
    std::optional<std::string> receive(double timeout_s, std::string* topic = nullptr);

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace packetgrid::net
