// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the broker's channel of a shard or an aggregator
// (docs/scale-out.md). It connects to NATS, subscribes each hub to its subjects, and moves
// every message the broker delivers onto the network thread, where the hubs live: a message
// for a hub's VPP to that hub, a device link's frame (MQTT, through the broker's listener) to
// the devices' channel as if it came over a WebSocket. After each input it publishes what
// the hubs have for the broker.

#include <atomic>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "packetgrid/net/detail/asio.hpp"
#include "packetgrid/net/detail/channel.hpp"
#include "packetgrid/net/detail/device_channel.hpp"
#include "packetgrid/net/detail/served_hubs.hpp"
#include "packetgrid/net/detail/server_clock.hpp"
#include "packetgrid/net/nats_connection.hpp"

namespace packetgrid::net::detail {

struct BrokerChannelParts {
    asio::io_context* ioc = nullptr;
    NatsOptions nats;
    std::vector<ServedHub>* hubs = nullptr;  ///< their `broker` facets
    const ServerClock* clock = nullptr;
    /// A shard's devices through the broker (null: none): their links' frames go to it.
    DeviceChannel* devices = nullptr;
    /// The hubs' answers to device links (a shard's cutoff).
    std::function<void(Replies&)> dispatch;
    std::function<SessionId()> next_session_id;
    std::function<void()> after_input;
    /// Stops the server (cut off from the broker, a shard or an aggregator cannot go on).
    std::function<void(const std::string&)> fail;
};

struct BrokerChannelCounters {
    /// Messages for no hub of this server (another VPP's subject, or not one of ours);
    /// device links seen through the broker, and the frames they carried; the links held
    /// now (a refused one is forgotten once its reply is out).
    std::int64_t unrouted = 0, device_links = 0, device_frames = 0, device_links_open = 0;
};

class BrokerChannel final : public Channel {
  public:
    explicit BrokerChannel(BrokerChannelParts parts);
    ~BrokerChannel() override;

    /// Connects (throws BrokerError naming the URL), subscribes every hub to its subjects
    /// (and a shard's device links), tells device links a shard is online, starts the reader.
    void open() override;
    /// Stops the reader thread (callable from any thread; the connection closes with it).
    void close() override;
    /// The hubs' messages for the broker.
    void drain() override;

    BrokerChannelCounters counters() const {
        BrokerChannelCounters c = counters_;
        c.device_links_open = static_cast<std::int64_t>(links_.size());
        return c;
    }
    /// The "broker" section of /api/state.
    void describe(nlohmann::ordered_json& out) const;

  private:
    class LinkSession;
    struct Link {
        std::shared_ptr<Session> session;
        std::unique_ptr<Peer> peer;
    };
    void on_message(const BrokerMessage& m);
    void on_device_frame(const BrokerMessage& m);
    void forget(const std::string& subject, SessionId id);

    BrokerChannelParts parts_;
    BrokerChannelCounters counters_;
    std::unique_ptr<NatsConnection> broker_;
    std::thread reader_;
    std::atomic<bool> stop_{false};
    std::unordered_map<std::string, Link> links_;  // by up subject
    std::int64_t refusals_logged_ = 0;
};

}  // namespace packetgrid::net::detail
