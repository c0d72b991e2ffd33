// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/ui_channel.hpp"

#include <fmt/format.h>

#include <cmath>

namespace packetgrid::net::detail {

using json = nlohmann::ordered_json;

namespace {

constexpr std::string_view kSignedOut =
    "the session has expired or its token was revoked: sign in again";
// What a stream gets before it closes for that reason.
constexpr std::string_view kSignedOutAck =
    R"({"type":"ack","ok":false,"why":"the session has expired or its token was revoked: sign in again"})";

}  // namespace

// One dashboard stream: who opened it, and its rate.
class UiChannel::UiPeer final : public Peer {
  public:
    UiPeer(UiChannel& channel, UiPrincipal who)
        : channel_(channel), who_(std::move(who)), rate_(channel.max_messages_per_s_) {}
    // Up to 16 times the limit is read, and answered with a polite close (frame());
    // beyond that the transport drops the connection.
    std::size_t max_message_bytes() const override { return 16 * kMaxUiMessageBytes; }
    // A page may only watch: pings keep it open, not its messages.
    bool listens_only() const override { return true; }
    void opened(const std::shared_ptr<Session>& self) override {
        const std::optional<Role> role = channel_.role(who_);
        if (role) channel_.streams_[self->id()] = {self, who_};
        self->send_now(channel_.feed_.hello_frame(role ? to_string(*role) : "none"), !role);
    }
    void frame(Session& self, std::string_view text) override {
        if (text.size() > kMaxUiMessageBytes)
            return self.close_too_big("a dashboard message is 4096 bytes at most");
        self.send_now(rate_.admit(1)
                          ? channel_.on_frame(who_, text)
                          : R"({"type":"ack","ok":false,"why":"too many messages: slow down"})",
                      false);
    }
    void closed(SessionId id) override { channel_.streams_.erase(id); }

  private:
    UiChannel& channel_;
    UiPrincipal who_;
    RateLimiter rate_;
};

UiChannel::UiChannel(asio::io_context& ioc,
                     OperatorApi& api,
                     UiFeed& feed,
                     const ServerClock& clock,
                     double max_messages_per_s,
                     std::function<void(json&)> describe,
                     const GridChannel* grid)
    : timer_(ioc),
      api_(api),
      feed_(feed),
      clock_(clock),
      max_messages_per_s_(max_messages_per_s),
      describe_(std::move(describe)),
      grid_(grid) {}

// The stream opens for a signed-in session or a viewer's or operator's bearer token, from the
// server's own page when a browser opens it (another site's page could otherwise open it
// with the operator's cookie).
Upgrade UiChannel::upgrade(const HttpRequestView& r) {
    if (r.target != "/ws/ui") return Upgrade::not_mine();
    const Caller c = caller_of(api_, r);
    const char* why = nullptr;
    if (!c.role || *c.role == Role::kGrid)
        why = "sign in first (or give a viewer or operator token)";
    else if (!r.origin.empty() && !same_origin(api_, r))
        why = "the live stream opens from this server's own page only";
    if (why) {
        Upgrade refused;
        refused.refusal = HttpReply{c.role ? 403 : 401, fmt::format("{{\"error\":\"{}\"}}\n", why)};
        return refused;
    }
    UiPrincipal who;
    if (c.by_session)
        who.session_id = std::string(cookie_value(r.cookie, kSessionCookie));
    else
        who.token =
            std::string(r.authorization.substr(std::min<std::size_t>(7, r.authorization.size())));
    return {std::make_unique<UiPeer>(*this, std::move(who)), {}, {}};
}

void UiChannel::open() {
    schedule();
}

void UiChannel::close() {
    timer_.cancel();
}

void UiChannel::schedule() {
    timer_.expires_after(std::chrono::milliseconds(100));
    timer_.async_wait([this](beast::error_code ec) {
        if (ec) return;
        send_frames();
        schedule();
    });
}

std::optional<Role> UiChannel::role(const UiPrincipal& who) {
    if (!who.session_id.empty())
        return api_.logins().use(who.session_id,
                                 [&](const std::string& t) { return api_.role_of(t); });
    const std::optional<Role> r = api_.role_of(who.token);
    return r == Role::kGrid ? std::nullopt : r;
}

std::string UiChannel::on_frame(const UiPrincipal& who, std::string_view text) {
    const json j = json::parse(text, nullptr, false);
    json reply{{"type", "ack"}};
    // Only a small integer is echoed: the page's id for the control, nothing else it sent.
    if (j.is_object())
        if (const auto id = j.find("id"); id != j.end() && id->is_number_integer() &&
                                          std::abs(id->get<std::int64_t>()) < (1ll << 53))
            reply["id"] = *id;
    auto refuse = [&](std::string_view why) {
        reply["ok"] = false;
        reply["why"] = why;
        return reply.dump(-1, ' ', false, json::error_handler_t::replace);
    };
    if (!j.is_object() || !j.contains("type") || !j["type"].is_string())
        return refuse("a UI message is a JSON object with a string 'type'");
    const std::optional<Role> r = role(who);
    if (!r) return refuse(kSignedOut);
    if (*r != Role::kOperator)
        return refuse("signed in as a viewer: you may watch but not control");
    const std::string& type = j["type"].get_ref<const std::string&>();
    if (type == "reference") {
        std::string vpp, why;
        double p_ref_mw = 0.0;
        if (!parse_reference_body(text, &vpp, &p_ref_mw, &why)) return refuse(why);
        const ReferenceOutcome outcome = api_.set_reference(vpp, p_ref_mw);
        if (outcome != ReferenceOutcome::kApplied) return refuse(why_not(outcome));
    } else if (type == "control") {
        const auto c = j.find("command");
        if (c == j.end() || !c->is_object()) return refuse("'command' must be a JSON object");
        const std::string command = c->dump();
        std::string why;
        if (!api_.check_command(command, &why)) return refuse(why);
        const std::size_t n = api_.forward_control(command);
        if (n == 0) return refuse("no grid process is connected");
        reply["forwarded_to"] = n;
    } else {
        return refuse("'type' must be \"control\" or \"reference\"");
    }
    reply["ok"] = true;
    return reply.dump(-1, ' ', false, json::error_handler_t::replace);
}

// The stream once went on after a sign-out or a revocation (only a control checked the
// role): each frame is for those who may still watch.
bool UiChannel::drop_signed_out() {
    for (auto it = streams_.begin(); it != streams_.end();) {
        const auto s = it->second.session.lock();
        if (s && role(it->second.who)) {
            ++it;
            continue;
        }
        if (s) s->send_now(std::string(kSignedOutAck), true);
        it = streams_.erase(it);
    }
    return !streams_.empty();
}

void UiChannel::send_frames() {
    if (!drop_signed_out()) return feed_.drop_pending();
    json view{{"t_s", clock_.now_s()}};
    describe_(view);
    view["server"]["ui_streams"] = streams_.size();
    view["server"]["ui_sessions"] = api_.logins().size();
    view["server"]["ui_frames_skipped"] = frames_skipped_;
    view["server"]["grid_connected"] = grid_ != nullptr && grid_->connected();
    const std::string frame = feed_.take_frame(std::move(view));
    // Coalesced: a stream still writing earlier frames (a slow browser) skips this one.
    for (auto& [id, stream] : streams_)
        if (auto s = stream.session.lock()) {
            if (s->queued_bytes() > 4 * frame.size())
                ++frames_skipped_;
            else
                s->send_now(frame, false);
        }
}

}  // namespace packetgrid::net::detail
