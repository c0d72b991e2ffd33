// SPDX-License-Identifier: MIT
// The VPP server's logic on its network thread: device and grid frames, the durable flush,
// publication to the grid side, the operator API's view of the server.
#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/percentile.hpp"
#include "packetgrid/net/detail/server_sessions.hpp"
#include "packetgrid/net/detail/web_assets.hpp"
#include "packetgrid/net/grid_protocol.hpp"

namespace packetgrid::net::detail {

namespace {

double wall_now_s() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}

template <typename T>
bool any_of_type(const std::vector<ServerMessage>& replies) {
    return std::any_of(replies.begin(), replies.end(),
                       [](const ServerMessage& m) { return std::holds_alternative<T>(m); });
}

bool any_error(const std::vector<ServerMessage>& replies, ErrorCode code) {
    return std::any_of(replies.begin(), replies.end(), [&](const ServerMessage& m) {
        const auto* e = std::get_if<ProtocolError>(&m);
        return e && e->code == code;
    });
}

}  // namespace

DeviceFrameResult ServerCore::on_device_frame(
    ConnectionId c, std::string_view text, bool admitted, int* hub_index_of, bool* authenticated) {
    replies_.clear();
    DeviceHub* hub = *hub_index_of >= 0 ? hubs[static_cast<std::size_t>(*hub_index_of)].get()
                                        : hubs.front().get();
    DeviceFrameResult out;
    if (!admitted) {
        ++counters.rate_limited_frames;
        hub->refuse({ErrorCode::kRateLimited,
                     fmt::format("more than {} messages per second on this connection",
                                 options.max_messages_per_s)},
                    replies_);
        out.reply = encode_frame(replies_, false);
        return out;
    }
    const ParsedFrame frame = parse_device_frame(text, options.max_batch_items);
    counters.items += static_cast<std::int64_t>(frame.items.size());
    if (frame.batch && frame.items.empty())
        hub->refuse({ErrorCode::kBadMessage, "a batch must carry at least one item"}, replies_);
    const double t = now_s();
    for (const auto& item : frame.items) {
        if (const auto* e = std::get_if<ProtocolError>(&item)) {
            hub->refuse(*e, replies_);
            if (!*authenticated) break;
            continue;
        }
        const auto& m = std::get<DeviceMessage>(item);
        const auto* h = std::get_if<Hello>(&m);
        if (!*authenticated && h == nullptr) {
            hub->refuse({ErrorCode::kNotRegistered, "say hello first"}, replies_);
            break;
        }
        if (h) {
            const int k = hub_index(h->vpp);
            if (k < 0 || (*hub_index_of >= 0 && k != *hub_index_of)) {
                hub->refuse({k < 0 ? ErrorCode::kUnknownVpp : ErrorCode::kBadMessage,
                             k < 0 ? "no such VPP here" : "a connection serves one VPP", h->device},
                            replies_);
                continue;
            }
            *hub_index_of = k;
            hub = hubs[static_cast<std::size_t>(k)].get();
        }
        hub->handle(c, m, t, replies_);
        *authenticated |= any_of_type<Welcome>(replies_);
    }
    if (!*authenticated) {
        // Before a device has said hello with its credential, one error and the connection
        // closes: a stranger's frame never earns a reply per item.
        ++counters.unauthenticated_closes;
        replies_.resize(std::min<std::size_t>(replies_.size(), 1));
        out.close = true;
    }
    note_device_errors(replies_, *hub_index_of);
    if (any_error(replies_, ErrorCode::kRevoked)) {
        ++counters.revoked_closes;
        out.close = true;
    }
    if (!replies_.empty()) out.reply = encode_frame(replies_, frame.batch);
    out.durable = state != nullptr;
    return out;
}

// In lockstep a refused report or request leaves its step to the deadline: the grid side
// is told why at once.
void ServerCore::note_device_errors(const std::vector<ServerMessage>& replies, int hub) {
    if (hub < 0 || !hubs[static_cast<std::size_t>(hub)]->options().lockstep) return;
    for (const auto& r : replies)
        if (const auto* e = std::get_if<ProtocolError>(&r)) {
            send_to_grid(encode_grid_error(fmt::format(
                "lockstep: the server refused a device message ({}: {}); its step closes at "
                "the report deadline",
                to_string(e->code), e->message)));
            break;
        }
}

std::string ServerCore::on_grid_frame(ConnectionId c,
                                      std::string_view text,
                                      bool* welcomed,
                                      bool* close) {
    GridMessage m;
    std::string why;
    const bool known = grid_sessions.count(c) != 0;
    if (!parse_grid_message(text, &m, &why)) {
        *close = !known;
        return encode_grid_error(why);
    }
    if (m.type == GridMessage::Type::kHello) {
        if (role_of(m.token) != Role::kGrid) {
            *close = true;
            return encode_grid_error("grid_hello without the grid credential");
        }
        *welcomed = true;
        std::vector<std::string> names;
        for (const auto& h : hubs) names.push_back(h->options().vpp);
        return encode_grid_welcome(names, hubs.front()->options().lockstep);
    }
    if (!known) {
        *close = true;
        return encode_grid_error("say grid_hello first");
    }
    if (m.type == GridMessage::Type::kLive) {
        ui_feed.add_grid_sample(m.sample);
        return "";
    }
    const int k = hub_index(m.vpp);
    if (k < 0) return encode_grid_error("no such VPP here");
    DeviceHub& hub = *hubs[static_cast<std::size_t>(k)];
    if (!hub.options().lockstep) {
        hub.set_reference_mw(m.p_ref_mw);
        return "";
    }
    AddressedReplies replies;
    if (!hub.lockstep_reference(m.step, m.p_ref_mw, now_s(), replies))
        return encode_grid_error(fmt::format("reference for step {} out of turn", m.step));
    dispatch(replies);
    publish();  // an aggregator's query or cutoff goes to the broker now
    return "";
}

void ServerCore::connection_closed(ConnectionId c) {
    for (auto& h : hubs) h->connection_closed(c, now_s());
    sessions.erase(c);
    grid_sessions.erase(c);
    ui_sessions.erase(c);
    publish();
}

void ServerCore::deliver(const std::shared_ptr<Session>& s,
                         std::string frame,
                         bool durable,
                         bool then_close) {
    if (!(durable && state)) {
        if (frame.empty())
            s->close();
        else
            s->send_now(std::move(frame), then_close);
        return;
    }
    held_.push_back({s, std::move(frame), then_close});
    if (!flush_posted_) {
        // After every frame already read: one transaction for all of them.
        flush_posted_ = true;
        asio::post(ioc, [this] { flush(); });
    }
}

void ServerCore::flush(bool full) {
    flush_posted_ = false;
    const double now_wall_s = wall_now_s();
    full = full || now_wall_s - full_write_wall_s_ >= 1.0;
    bool ledger = false;
    for (const auto& h : hubs) ledger = ledger || h->has_ledger_changes();
    if (state && (full || ledger)) {
        std::vector<std::pair<std::string, DurableHub>> changes;
        for (auto& h : hubs) changes.emplace_back(h->options().vpp, h->take_changes(full));
        try {
            state->write(changes, base, now_wall_s);
            ++counters.state_commits;
            if (full) full_write_wall_s_ = now_wall_s;
        } catch (const core::Error& e) {
            // A server that cannot keep its ledger stops before granting more.
            return fail(std::string("the state cannot be written: ") + e.what());
        }
    }
    std::vector<Held> held;
    held.swap(held_);
    for (auto& h : held)
        if (auto s = h.session.lock()) {
            if (h.frame.empty())
                s->close();
            else
                s->send_now(std::move(h.frame), h.then_close);
        }
}

void ServerCore::dispatch(AddressedReplies& replies) {
    if (replies.empty()) return;
    // Grouped by connection, in the order given (stable: a connection's grants precede its
    // StepGo).
    std::stable_sort(replies.begin(), replies.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<ServerMessage> batch;
    for (std::size_t i = 0; i < replies.size();) {
        const ConnectionId c = replies[i].first;
        batch.clear();
        for (; i < replies.size() && replies[i].first == c; ++i)
            batch.push_back(std::move(replies[i].second));
        const auto it = sessions.find(c);
        if (it == sessions.end()) continue;
        if (auto session = it->second.lock())
            deliver(session, encode_frame(batch, true), true, false);
    }
    replies.clear();
}

// A line per incomplete state would flood the log while devices lag: the first one, then a
// summary at most every 10 s of wall time.
void ServerCore::note_incomplete(const std::string& vpp, const PublishedState& p) {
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

void ServerCore::send_to_grid(const std::string& frame) {
    for (auto& [id, weak] : grid_sessions)
        if (auto session = weak.lock()) session->send_now(frame, false);
}

void ServerCore::publish() {
    AddressedReplies replies;
    for (std::size_t i = 0; i < hubs.size(); ++i) {
        auto& h = hubs[i];
        if (h->options().lockstep) h->flush_waiting_reference(now_s(), replies);
        for (const auto& p : h->take_published()) {
            if (p.missing > 0) note_incomplete(h->options().vpp, p);
            latest_state[i] = encode_vpp_state(h->options().vpp, p.step, p.report, p.missing);
            send_to_grid(latest_state[i]);
        }
    }
    dispatch(replies);
    if (!broker) return;
    try {
        for (auto& h : hubs)
            for (const auto& m : h->take_broker_messages()) broker->publish(m.subject, m.payload);
    } catch (const BrokerError& e) {
        // A shard or an aggregator cut off from the broker cannot take part in a step.
        fail(e.what());
    }
}

std::optional<Role> ServerCore::role_of(std::string_view token) {
    return credentials->role_of(std::string(token));
}

bool ServerCore::set_reference(const std::string& vpp, double p_ref_mw) {
    const int k = hub_index(vpp);
    if (k < 0) return false;
    hubs[static_cast<std::size_t>(k)]->set_reference_mw(p_ref_mw);
    ui_feed.add_event(
        {{"t_s", now_s()},
         {"kind", "operator"},
         {"command", {{"command", "reference"}, {"vpp", vpp}, {"p_ref_mw", p_ref_mw}}},
         {"applied", true}});
    return true;
}

bool ServerCore::check_command(const std::string& command, std::string* why) {
    return !options.check_command || options.check_command(command, why);
}

std::size_t ServerCore::forward_control(const std::string& command) {
    if (grid_sessions.empty()) return 0;
    send_to_grid(encode_grid_control(command));
    return grid_sessions.size();
}

std::optional<std::string> ServerCore::web_file(std::string_view name) {
    return detail::web_file(name, options.web_root);
}

namespace {

nlohmann::ordered_json server_json(const ServerCounters& c) {
    return {{"connections_open", c.connections_open},
            {"connections_accepted", c.connections_accepted},
            {"connections_refused", c.connections_refused},
            {"frames", c.frames},
            {"items", c.items},
            {"oversize_closes", c.oversize_closes},
            {"rate_limited_frames", c.rate_limited_frames},
            {"timeouts", c.timeouts},
            {"http_requests", c.http_requests},
            {"http_errors", c.http_errors},
            {"unauthenticated_closes", c.unauthenticated_closes},
            {"slow_consumer_closes", c.slow_consumer_closes},
            {"revoked_closes", c.revoked_closes},
            {"tls_failures", c.tls_failures},
            {"accept_errors", c.accept_errors},
            {"handler_exceptions", c.handler_exceptions},
            {"state_commits", c.state_commits},
            {"broker_unrouted", c.broker_unrouted},
            {"broker_device_links", c.broker_device_links}};
}

nlohmann::ordered_json hub_json(const DeviceHub& h, double t_s) {
    nlohmann::ordered_json v;
    const HubState st = h.state(t_s);
    v["p_mw"] = st.p_mw;
    v["ledger_p_mw"] = st.ledger_p_mw;
    v["p_base_mw"] = st.p_base_mw;
    v["p_ref_mw"] = st.p_ref_mw;
    v["p_target_mw"] = st.p_target_mw;
    v["e_mwh"] = st.e_mwh;
    v["e_capacity_mwh"] = st.e_capacity_mwh;
    v["soc"] = st.e_capacity_mwh > 0.0 ? st.e_mwh / st.e_capacity_mwh : 0.0;
    v["devices"] = st.devices;
    v["devices_online"] = st.devices_online;
    v["reporting"] = st.reporting;
    v["charging"] = st.charging;
    v["discharging"] = st.discharging;
    v["opted_out"] = st.opted_out;
    const DeviceHubOptions& o = h.options();
    v["role"] = o.role == HubRole::kWhole   ? "whole"
                : o.role == HubRole::kShard ? "shard"
                                            : "aggregator";
    if (o.role != HubRole::kWhole) v["shards"] = o.shards;
    if (o.role == HubRole::kShard) v["shard"] = o.shard;
    HubCounters c = h.counters();
    auto& k = v["counters"];
    c.visit([&](const char* name, std::int64_t& x) { k[name] = x; });
    k["request_to_decision_p50_ms"] = core::percentile(h.decision_latency_ms(), 0.5);
    k["request_to_decision_p99_ms"] = core::percentile(h.decision_latency_ms(), 0.99);
    if (o.role == HubRole::kAggregator) {
        k["step_completion_p50_ms"] = core::percentile(h.step_completion_ms(), 0.5);
        k["step_completion_p99_ms"] = core::percentile(h.step_completion_ms(), 0.99);
    }
    for (int e = 0; e < kErrorCodeCount; ++e)
        k["errors_by_code"][to_string(static_cast<ErrorCode>(e))] = c.errors_by_code[e];
    return v;
}

}  // namespace

std::optional<Role> ServerCore::ui_role(const UiPrincipal& who) {
    if (!who.session_id.empty())
        return ui_logins.use(who.session_id, [&](const std::string& t) { return role_of(t); });
    const std::optional<Role> r = role_of(who.token);
    return r == Role::kGrid ? std::nullopt : r;
}

std::string ServerCore::on_ui_frame(const UiPrincipal& who, std::string_view text) {
    using json = nlohmann::ordered_json;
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
    const std::optional<Role> role = ui_role(who);
    if (!role) return refuse("the session has expired or its token was revoked: sign in again");
    if (*role != Role::kOperator)
        return refuse("signed in as a viewer: you may watch but not control");
    const std::string& type = j["type"].get_ref<const std::string&>();
    if (type == "reference") {
        std::string vpp, why;
        double p_ref_mw = 0.0;
        if (!parse_reference_body(text, &vpp, &p_ref_mw, &why)) return refuse(why);
        if (!set_reference(vpp, p_ref_mw)) return refuse("no such VPP here");
    } else if (type == "control") {
        const auto c = j.find("command");
        if (c == j.end() || !c->is_object()) return refuse("'command' must be a JSON object");
        const std::string command = c->dump();
        std::string why;
        if (!check_command(command, &why)) return refuse(why);
        const std::size_t n = forward_control(command);
        if (n == 0) return refuse("no grid process is connected");
        reply["forwarded_to"] = n;
    } else {
        return refuse("'type' must be \"control\" or \"reference\"");
    }
    reply["ok"] = true;
    return reply.dump(-1, ' ', false, json::error_handler_t::replace);
}

void ServerCore::send_ui_frames() {
    if (ui_sessions.empty()) return ui_feed.drop_pending();
    nlohmann::ordered_json view{{"t_s", now_s()}};
    for (const auto& h : hubs) view["vpp"][h->options().vpp] = hub_json(*h, now_s());
    view["server"] = server_json(counters);
    view["server"]["ui_streams"] = ui_sessions.size();
    view["server"]["ui_sessions"] = ui_logins.size();
    view["server"]["ui_frames_skipped"] = ui_frames_skipped;
    view["server"]["grid_connected"] = !grid_sessions.empty();
    const std::string frame = ui_feed.take_frame(std::move(view));
    // Coalesced: a stream still writing earlier frames (a slow browser) skips this one.
    for (auto& [id, weak] : ui_sessions)
        if (auto s = weak.lock()) {
            if (s->queued_bytes() > 4 * frame.size())
                ++ui_frames_skipped;
            else
                s->send_now(frame, false);
        }
}

std::string ServerCore::state_json() {
    nlohmann::ordered_json j;
    j["protocol"] = kProtocolVersion;
    j["t_s"] = now_s();
    j["tls"] = tls.has_value();
    j["server"] = server_json(counters);
    std::int64_t recovered = 0;
    for (const auto& h : hubs) recovered += h->counters().recovered_packets;
    j["recovery"] = {
        {"restored", restored}, {"downtime_s", downtime_s}, {"recovered_packets", recovered}};
    if (broker) {
        const BrokerCounters b = broker->counters();
        j["broker"] = {{"url", broker->url()},         {"connected", broker->connected()},
                       {"messages_in", b.messages_in}, {"messages_out", b.messages_out},
                       {"bytes_in", b.bytes_in},       {"bytes_out", b.bytes_out},
                       {"reconnects", b.reconnects}};
    }
    for (const auto& h : hubs) j["vpp"][h->options().vpp] = hub_json(*h, now_s());
    return j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
}

}  // namespace packetgrid::net::detail
