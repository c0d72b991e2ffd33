// SPDX-License-Identifier: MIT
#include "packetgrid/net/device_transport.hpp"

#include <fmt/format.h>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/broker_subjects.hpp"
#include "packetgrid/net/ws_client.hpp"

namespace packetgrid::net {

namespace {

class WebSocketDeviceTransport final : public DeviceTransport {
  public:
    WebSocketDeviceTransport(const Endpoint& server, double timeout_s) {
        ws_.connect(server, "/ws/device", timeout_s);
    }
    void send(const std::string& frame, double timeout_s) override { ws_.send(frame, timeout_s); }
    std::optional<std::string> receive(double timeout_s) override { return ws_.receive(timeout_s); }
    void close() override { ws_.close(); }

  private:
    WsClient ws_;
};

class MqttDeviceTransport final : public DeviceTransport {
  public:
    MqttDeviceTransport(const MqttOptions& o,
                        const std::string& vpp,
                        int shard,
                        const std::string& client)
        : mqtt_(o),
          up_(device_up_topic(vpp, shard, client)),
          online_(shard_online_topic(vpp, shard)) {
        mqtt_.subscribe(device_down_topic(vpp, shard, client));
        mqtt_.subscribe(online_);
    }
    void send(const std::string& frame, double) override { mqtt_.publish(up_, frame); }
    std::optional<std::string> receive(double timeout_s) override {
        std::string topic;
        auto frame = mqtt_.receive(timeout_s, &topic);
        if (frame && topic == online_) throw core::IoError("the shard started again");
        return frame;
    }
    void close() override {}  // the client disconnects when it goes

  private:
    MqttClient mqtt_;
    std::string up_, online_;
};

}  // namespace

std::unique_ptr<DeviceTransport> connect_device_websocket(const Endpoint& server,
                                                          double timeout_s) {
    return std::make_unique<WebSocketDeviceTransport>(server, timeout_s);
}

std::unique_ptr<DeviceTransport> connect_device_mqtt(MqttOptions o,
                                                     const std::string& vpp,
                                                     int shard,
                                                     const std::string& client) {
    o.client_id = fmt::format("pg-{}-{}-{}", vpp, shard, client);
    return std::make_unique<MqttDeviceTransport>(o, vpp, shard, client);
}

}  // namespace packetgrid::net
