// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/grid_channel.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cstdio>

#include "packetgrid/net/grid_protocol.hpp"

namespace packetgrid::net::detail {

namespace {

double wall_now_s() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}

}  // namespace

// One grid link: whether it has said hello.
class GridChannel::GridPeer final : public Peer {
  public:
    explicit GridPeer(GridChannel& channel) : channel_(channel) {}
    std::size_t max_message_bytes() const override { return channel_.max_message_bytes_; }
    void opened(const std::shared_ptr<Session>& self) override { self_ = self; }
    void frame(Session& self, std::string_view text) override {
        bool welcomed = false, let_go = false;
        std::string reply = channel_.on_frame(self.id(), text, &welcomed, &let_go);
        if (!reply.empty()) self.send_now(std::move(reply), let_go);
        if (!welcomed) return;
        channel_.grid_sessions_[self.id()] = self_;
        for (const auto& state : channel_.latest_state_)
            if (!state.empty()) self.send_now(state, false);
    }
    void closed(SessionId id) override { channel_.grid_sessions_.erase(id); }

  private:
    GridChannel& channel_;
    std::weak_ptr<Session> self_;
};

GridChannel::GridChannel(std::vector<ServedHub>& hubs,
                         std::size_t max_message_bytes,
                         const ServerClock& clock,
                         std::function<std::optional<Role>(std::string_view)> roles,
                         UiFeed& feed,
                         std::function<void(Replies&)> devices)
    : hubs_(hubs),
      max_message_bytes_(max_message_bytes),
      clock_(clock),
      roles_(std::move(roles)),
      feed_(feed),
      devices_(std::move(devices)),
      latest_state_(hubs.size()) {}

Upgrade GridChannel::upgrade(const HttpRequestView& r) {
    if (r.target != "/ws/grid") return Upgrade::not_mine();
    return {std::make_unique<GridPeer>(*this), {}, {}};
}

std::string GridChannel::on_frame(SessionId c, std::string_view text, bool* welcomed, bool* close) {
    GridMessage m;
    std::string why;
    const bool known = grid_sessions_.count(c) != 0;
    if (!parse_grid_message(text, &m, &why)) {
        *close = !known;
        return encode_grid_error(why);
    }
    if (m.type == GridMessage::Type::kHello) {
        if (roles_(m.token) != Role::kGrid) {
            *close = true;
            return encode_grid_error("grid_hello without the grid credential");
        }
        *welcomed = true;
        std::vector<std::string> names;
        for (const auto& h : hubs_) names.push_back(h.vpp());
        return encode_grid_welcome(names, hubs_.front().grid->lockstep());
    }
    if (!known) {
        *close = true;
        return encode_grid_error("say grid_hello first");
    }
    if (m.type == GridMessage::Type::kLive) {
        feed_.add_grid_sample(m.sample);
        return "";
    }
    const int k = hub_index(hubs_, m.vpp);
    if (k < 0) return encode_grid_error("no such VPP here");
    GridVpp& hub = *hubs_[static_cast<std::size_t>(k)].grid;
    Replies replies;
    if (!hub.reference(m.step, m.p_ref_mw, clock_.now_s(), replies))
        return encode_grid_error(fmt::format("reference for step {} out of turn", m.step));
    devices_(replies);
    return "";
}

// A line per incomplete state would flood the log while devices lag: the first one, then a
// summary at most every 10 s of wall time.
void GridChannel::note_incomplete(const std::string& vpp, const PublishedState& p) {
    ++incomplete_unlogged_;
    const double now = wall_now_s();
    if (now - incomplete_logged_wall_s_ < 10.0) return;
    std::fprintf(stderr,
                 "vpp-server: %s: %lld state(s) published with devices missing their report "
                 "deadline (latest: step %lld, %lld missing)\n",
                 vpp.c_str(), static_cast<long long>(incomplete_unlogged_),
                 static_cast<long long>(p.step), static_cast<long long>(p.missing));
    incomplete_unlogged_ = 0;
    incomplete_logged_wall_s_ = now;
}

void GridChannel::drain() {
    for (std::size_t i = 0; i < hubs_.size(); ++i) {
        for (const auto& p : hubs_[i].grid->take_published()) {
            if (p.missing > 0) note_incomplete(hubs_[i].vpp(), p);
            latest_state_[i] = encode_vpp_state(hubs_[i].vpp(), p.step, p.report, p.missing);
            send_to_grid(latest_state_[i]);
        }
    }
}

void GridChannel::send_to_grid(const std::string& frame) {
    for (auto& [id, weak] : grid_sessions_)
        if (auto session = weak.lock()) session->send_now(frame, false);
}

std::size_t GridChannel::forward_control(const std::string& command) {
    if (grid_sessions_.empty()) return 0;
    send_to_grid(encode_grid_control(command));
    return grid_sessions_.size();
}

}  // namespace packetgrid::net::detail
