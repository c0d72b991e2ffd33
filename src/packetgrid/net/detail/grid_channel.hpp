// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the grid side's channel, /ws/grid (docs/protocol.md, "The grid
// side"). The grid process (through the bridge) says hello with the grid credential, then
// gets each VPP's state every period and sends references; its live samples go to the
// dashboard's feed, and the operator's commands go to it.

#include <functional>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "packetgrid/net/credentials.hpp"
#include "packetgrid/net/detail/channel.hpp"
#include "packetgrid/net/detail/served_hubs.hpp"
#include "packetgrid/net/detail/server_clock.hpp"
#include "packetgrid/net/detail/ui_feed.hpp"

namespace packetgrid::net::detail {

class GridChannel final : public Channel {
  public:
    /// `hubs` the grid sees (their `grid` facet); `roles` tells a token's role; `devices`
    /// takes the hubs' answers to device links (a lockstep decision).
    GridChannel(std::vector<ServedHub>& hubs,
                std::size_t max_message_bytes,
                const ServerClock& clock,
                std::function<std::optional<Role>(std::string_view token)> roles,
                UiFeed& feed,
                std::function<void(Replies&)> devices);

    /// /ws/grid.
    Upgrade upgrade(const HttpRequestView& r) override;
    /// The hubs' new states to every grid session.
    void drain() override;

    /// Sends a frame to every grid session that said hello.
    void send_to_grid(const std::string& frame);
    /// An operator's command (JSON) to the grid processes; how many there are.
    std::size_t forward_control(const std::string& command);
    bool connected() const { return !grid_sessions_.empty(); }

  private:
    class GridPeer;
    /// A grid frame from session `c`; the reply ("" for none). `welcomed` on a good hello;
    /// `close` when the client is not the grid's and is to be let go.
    std::string on_frame(SessionId c, std::string_view text, bool* welcomed, bool* close);
    void note_incomplete(const std::string& vpp, const PublishedState& p);

    std::vector<ServedHub>& hubs_;
    std::size_t max_message_bytes_;
    const ServerClock& clock_;
    std::function<std::optional<Role>(std::string_view)> roles_;
    UiFeed& feed_;
    std::function<void(Replies&)> devices_;
    std::unordered_map<SessionId, std::weak_ptr<Session>> grid_sessions_;
    std::vector<std::string> latest_state_;  // per hub, for a grid side that connects late
    std::int64_t incomplete_unlogged_ = 0;
    double incomplete_logged_wall_s_ = -1e300;
};

}  // namespace packetgrid::net::detail
