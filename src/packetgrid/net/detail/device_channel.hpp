// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the devices' channel (docs/protocol.md, "Device to server"). A device
// link is a WebSocket at /ws/device or an MQTT link through the broker (broker_channel.hpp);
// each of its frames is parsed, its items handed to the link's VPP's hub, and what the hub
// answers to the link goes back as one frame (a batch for a batch). Before a link has said
// hello with a device's own credential, one error and it is closed. The hubs' answers to other
// links (a lockstep decision) go to theirs. With a durable state, replies wait for it.

#include <algorithm>
#include <functional>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "packetgrid/net/detail/channel.hpp"
#include "packetgrid/net/detail/durable_ledger.hpp"
#include "packetgrid/net/detail/served_hubs.hpp"
#include "packetgrid/net/detail/server_clock.hpp"

namespace packetgrid::net::detail {

struct DeviceChannelOptions {
    std::size_t max_message_bytes = 1 << 20;
    std::size_t max_batch_items = 20000;
    /// Per link, messages (batch items) per second, with a burst of one second's worth.
    double max_messages_per_s = 200000.0;
    /// The hubs decide in lockstep: a refused report or request is told to the grid side.
    bool lockstep = false;
};

struct DeviceChannelCounters {
    std::int64_t items = 0, rate_limited_frames = 0;
    /// Links closed for speaking before a hello, and for a revoked credential.
    std::int64_t unauthenticated_closes = 0, revoked_closes = 0;
};

class DeviceChannel final : public Channel {
  public:
    /// `hubs` with devices (their `devices` facet); `tell_grid` sends a frame to the grid side.
    DeviceChannel(const DeviceChannelOptions& o,
                  std::vector<ServedHub>& hubs,
                  const ServerClock& clock,
                  DurableLedger& ledger,
                  std::function<void(const std::string&)> tell_grid);

    /// /ws/device.
    Upgrade upgrade(const HttpRequestView& r) override;
    /// A peer for a device link that does not come through the listener (through the broker).
    std::unique_ptr<Peer> make_peer();
    /// Sends the hubs' answers to the links they are addressed to (one batch frame each),
    /// through the durable state.
    void dispatch(Replies& replies);
    const DeviceChannelCounters& counters() const { return counters_; }

  private:
    class DevicePeer;
    struct LinkState {
        int hub = -1;  // its VPP, from its first hello
        bool authenticated = false;
    };
    DeviceHub& hub_of(const LinkState& link) {
        return *hubs_[static_cast<std::size_t>(std::max(link.hub, 0))].devices;
    }
    /// A frame whose first `charged` items the link's `rate` has counted.
    void on_frame(const std::shared_ptr<Session>& s,
                  std::string_view text,
                  RateLimiter& rate,
                  std::size_t charged,
                  LinkState& link);
    /// Answers a frame over the link's rate with one error, at once.
    void refuse_rate(const std::shared_ptr<Session>& s, LinkState& link);
    /// Hands the frame's items to the link's hub.
    void handle_items(SessionId c, const ParsedFrame& frame, LinkState& link);
    /// Moves the answers to `c` out of replies_ (in order) into mine_, the others to others_.
    void split_replies(SessionId c);
    void note_device_errors(const std::vector<ServerMessage>& replies);
    void closed(SessionId id);

    DeviceChannelOptions options_;
    std::vector<ServedHub>& hubs_;
    const ServerClock& clock_;
    DurableLedger& ledger_;
    std::function<void(const std::string&)> tell_grid_;
    DeviceChannelCounters counters_;
    std::unordered_map<SessionId, std::weak_ptr<Session>> sessions_;
    Replies replies_, others_;         // reused per frame
    std::vector<ServerMessage> mine_;  // the frame's own answers
};

}  // namespace packetgrid::net::detail
