// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/device_channel.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <optional>

#include "packetgrid/net/grid_protocol.hpp"

namespace packetgrid::net::detail {

static_assert(std::is_same_v<SessionId, ConnectionId>, "a hub's connection is a session");

namespace {

bool any_error(const std::vector<ServerMessage>& replies, ErrorCode code) {
    return std::any_of(replies.begin(), replies.end(), [&](const ServerMessage& m) {
        const auto* e = std::get_if<ProtocolError>(&m);
        return e && e->code == code;
    });
}

// The error of a run of alike items once took 68 bytes for each 3-byte "{}": a run of the
// same refusal of items that named no device is one error, and a frame's errors take at most
// twice its bytes (and 1 KiB) in all; past that one more error says how many were left out.
// The hub's answers that are not errors (grants, denies, welcomes) are never left out.
void bound_errors(std::vector<ServerMessage>& replies, std::size_t request_bytes) {
    const std::size_t budget = 2 * request_bytes + 1024;
    std::vector<ServerMessage> kept;
    kept.reserve(replies.size());
    std::size_t bytes = 0, left_out = 0, run = 0;
    std::optional<ErrorCode> left_out_code;
    auto end_run = [&] {
        if (run > 1)
            std::get<ProtocolError>(kept.back()).message +=
                fmt::format(" (and the {} items after it)", run - 1);
        run = 0;
    };
    for (auto& m : replies) {
        auto* e = std::get_if<ProtocolError>(&m);
        const auto* last = kept.empty() ? nullptr : std::get_if<ProtocolError>(&kept.back());
        if (e && run > 0 && e->device < 0 && last && last->device < 0 && last->code == e->code &&
            last->message == e->message) {
            ++run;
            continue;
        }
        end_run();
        if (e && bytes + e->message.size() + 96 > budget) {
            if (!left_out_code) left_out_code = e->code;
            ++left_out;
            continue;
        }
        if (e) {
            bytes += e->message.size() + 96;  // its code, device and seq besides the message
            run = 1;
        }
        kept.push_back(std::move(m));
    }
    end_run();
    if (left_out > 0)
        kept.emplace_back(ProtocolError{
            *left_out_code,
            fmt::format("{} more errors in this frame left out: a frame's errors are bounded by "
                        "its size",
                        left_out)});
    replies = std::move(kept);
}

}  // namespace

// One device link: its VPP, whether a device has said hello on it, its rate.
class DeviceChannel::DevicePeer final : public Peer {
  public:
    DevicePeer(DeviceChannel& channel, double rate) : channel_(channel), rate_(rate) {}
    std::size_t max_message_bytes() const override { return channel_.options_.max_message_bytes; }
    void opened(const std::shared_ptr<Session>& self) override {
        self_ = self;
        channel_.sessions_[self->id()] = self;
    }
    void frame(Session&, std::string_view text) override {
        const auto self = self_.lock();
        if (!self) return;
        // The frame's items count against the rate before it is parsed: a flood costs the
        // server no parsing.
        const std::size_t items =
            std::max<std::size_t>(1, std::count(text.begin(), text.end(), '{'));
        if (!rate_.admit(items)) return channel_.refuse_rate(self, link_);
        channel_.on_frame(self, text, rate_, items, link_);
    }
    void closed(SessionId id) override { channel_.closed(id); }

  private:
    DeviceChannel& channel_;
    RateLimiter rate_;
    LinkState link_;
    std::weak_ptr<Session> self_;
};

DeviceChannel::DeviceChannel(const DeviceChannelOptions& o,
                             std::vector<ServedHub>& hubs,
                             const ServerClock& clock,
                             DurableLedger& ledger,
                             std::function<void(const std::string&)> tell_grid)
    : options_(o), hubs_(hubs), clock_(clock), ledger_(ledger), tell_grid_(std::move(tell_grid)) {}

Upgrade DeviceChannel::upgrade(const HttpRequestView& r) {
    if (r.target != "/ws/device") return Upgrade::not_mine();
    return {make_peer(), {}, {}};
}

std::unique_ptr<Peer> DeviceChannel::make_peer() {
    return std::make_unique<DevicePeer>(*this, options_.max_messages_per_s);
}

void DeviceChannel::handle_items(SessionId c, const ParsedFrame& frame, LinkState& link) {
    counters_.items += static_cast<std::int64_t>(frame.items.size());
    if (frame.batch && frame.items.empty())
        hub_of(link).refuse(c, {ErrorCode::kBadMessage, "a batch must carry at least one item"},
                            replies_);
    const double t = clock_.now_s();
    for (const auto& item : frame.items) {
        if (const auto* e = std::get_if<ProtocolError>(&item)) {
            hub_of(link).refuse(c, *e, replies_);
            if (!link.authenticated) break;
            continue;
        }
        const auto& m = std::get<DeviceMessage>(item);
        const auto* h = std::get_if<Hello>(&m);
        if (!link.authenticated && h == nullptr) {
            hub_of(link).refuse(c, {ErrorCode::kNotRegistered, "say hello first"}, replies_);
            break;
        }
        if (h) {
            const int k = hub_index(hubs_, h->vpp);
            if (k < 0 || (link.hub >= 0 && k != link.hub)) {
                hub_of(link).refuse(
                    c,
                    {k < 0 ? ErrorCode::kUnknownVpp : ErrorCode::kBadMessage,
                     k < 0 ? "no such VPP here" : "a connection serves one VPP", h->device},
                    replies_);
                continue;
            }
            link.hub = k;
        }
        const std::size_t before = replies_.size();
        hub_of(link).handle(c, m, t, replies_);
        for (std::size_t i = before; i < replies_.size() && !link.authenticated; ++i)
            link.authenticated =
                replies_[i].first == c && std::holds_alternative<Welcome>(replies_[i].second);
    }
}

void DeviceChannel::split_replies(SessionId c) {
    mine_.clear();
    others_.clear();
    for (auto& [to, m] : replies_)
        if (to == c)
            mine_.push_back(std::move(m));
        else
            others_.emplace_back(to, std::move(m));
    replies_.clear();
}

void DeviceChannel::refuse_rate(const std::shared_ptr<Session>& s, LinkState& link) {
    replies_.clear();
    const SessionId c = s->id();
    ++counters_.rate_limited_frames;
    hub_of(link).refuse(
        c,
        {ErrorCode::kRateLimited, fmt::format("more than {} messages per second on this connection",
                                              options_.max_messages_per_s)},
        replies_);
    split_replies(c);
    // Answered at once: a refused frame changes nothing the durable state keeps.
    s->send_now(encode_frame(mine_, false), false);
}

void DeviceChannel::on_frame(const std::shared_ptr<Session>& s,
                             std::string_view text,
                             RateLimiter& rate,
                             std::size_t charged,
                             LinkState& link) {
    const ParsedFrame frame = parse_device_frame(text, options_.max_batch_items);
    // Items that are not objects ("1", "[]") escaped the count of '{': every item is
    // charged, parsed or not.
    if (frame.items.size() > charged && !rate.admit(frame.items.size() - charged))
        return refuse_rate(s, link);
    replies_.clear();
    const SessionId c = s->id();
    const bool batch = frame.batch;
    handle_items(c, frame, link);
    split_replies(c);
    bound_errors(mine_, text.size());
    bool close = false;
    if (!link.authenticated) {
        // Before a device has said hello with its credential, one error and the connection
        // closes: a stranger's frame never earns a reply per item.
        ++counters_.unauthenticated_closes;
        mine_.resize(std::min<std::size_t>(mine_.size(), 1));
        close = true;
    }
    if (options_.lockstep && link.hub >= 0) note_device_errors(mine_);
    if (any_error(mine_, ErrorCode::kRevoked)) {
        ++counters_.revoked_closes;
        close = true;
    }
    std::string reply = mine_.empty() ? std::string() : encode_frame(mine_, batch);
    if (!reply.empty() || close) ledger_.deliver(s, std::move(reply), ledger_.enabled(), close);
    dispatch(others_);
}

// In lockstep a refused report or request leaves its step to the deadline: the grid side
// is told why at once.
void DeviceChannel::note_device_errors(const std::vector<ServerMessage>& replies) {
    for (const auto& r : replies)
        if (const auto* e = std::get_if<ProtocolError>(&r)) {
            tell_grid_(encode_grid_error(fmt::format(
                "lockstep: the server refused a device message ({}: {}); its step closes at "
                "the report deadline",
                to_string(e->code), e->message)));
            break;
        }
}

void DeviceChannel::dispatch(Replies& replies) {
    if (replies.empty()) return;
    // Grouped by connection, in the order given (stable: a connection's grants precede its
    // StepGo).
    std::stable_sort(replies.begin(), replies.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<ServerMessage> batch;
    for (std::size_t i = 0; i < replies.size();) {
        const SessionId c = replies[i].first;
        batch.clear();
        for (; i < replies.size() && replies[i].first == c; ++i)
            batch.push_back(std::move(replies[i].second));
        const auto it = sessions_.find(c);
        if (it == sessions_.end()) continue;
        if (auto session = it->second.lock())
            ledger_.deliver(session, encode_frame(batch, true), true, false);
    }
    replies.clear();
}

void DeviceChannel::closed(SessionId id) {
    Replies out;
    const double t = clock_.now_s();
    for (auto& h : hubs_) h.devices->connection_closed(id, t, out);
    sessions_.erase(id);
    dispatch(out);
}

}  // namespace packetgrid::net::detail
