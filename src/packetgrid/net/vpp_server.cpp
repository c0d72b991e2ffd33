// SPDX-License-Identifier: MIT
#include "packetgrid/net/vpp_server.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <deque>
#include <future>
#include <nlohmann/json.hpp>
#include <thread>
#include <unordered_map>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"
#include "packetgrid/core/percentile.hpp"
#include "packetgrid/net/detail/asio.hpp"
#include "packetgrid/net/grid_protocol.hpp"
#include "packetgrid/sim/pacer.hpp"

namespace packetgrid::net {

bool VppServerOptions::is_valid(core::Refusal* why) const {
    const std::size_t vpp_count = vpps.size();
    PG_CHECK_OPTION(why, vpp_count, vpp_count > 0);
    for (const auto& v : vpps)
        if (!v.is_valid(why)) return false;
    for (std::size_t i = 0; i < vpps.size(); ++i)
        for (std::size_t j = 0; j < i; ++j) {
            const std::string& vpp_name = vpps[i].vpp;
            PG_CHECK_OPTION(why, vpp_name, vpp_name != vpps[j].vpp);
        }
    PG_CHECK_OPTION(why, max_message_bytes,
                    max_message_bytes >= 1024 && max_message_bytes <= (64u << 20));
    PG_CHECK_OPTION(why, max_batch_items, max_batch_items >= 1);
    PG_CHECK_OPTION(why, max_messages_per_s, max_messages_per_s > 0.0);
    PG_CHECK_OPTION(why, max_connections, max_connections >= 1);
    PG_CHECK_OPTION(why, io_timeout_s, io_timeout_s > 0.0 && io_timeout_s <= 3600.0);
    PG_CHECK_OPTION(why, speed, sim::is_valid_speed(speed));
    return true;
}

namespace {

// Replies queued on one connection beyond this many bytes stop its reads until they drain:
// a client that sends without reading cannot grow the server's memory.
constexpr std::size_t kMaxQueuedBytes = 8u << 20;

std::chrono::steady_clock::duration seconds(double s) {
    return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(s));
}

}  // namespace

struct VppServer::Impl {
    class WsSession;
    class HttpSession;

    VppServerOptions options;
    asio::io_context ioc{1};
    tcp::acceptor acceptor{ioc};
    std::vector<std::unique_ptr<DeviceHub>> hubs;
    std::vector<std::unique_ptr<asio::steady_timer>> period_timers;
    ServerCounters counters;
    std::thread thread;
    ConnectionId next_id = 1;
    std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
    std::unordered_map<ConnectionId, std::weak_ptr<WsSession>> sessions;
    bool started = false, stopped = false;
    std::uint16_t bound_port = 0;

    // Server time: seconds since start, at the speed factor.
    double now_s() const {
        return options.speed *
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    int hub_index(const std::string& vpp) const {
        if (vpp.empty()) return 0;
        for (std::size_t i = 0; i < hubs.size(); ++i)
            if (hubs[i]->options().vpp == vpp) return static_cast<int>(i);
        return -1;
    }
    // False if there is no such VPP.
    bool set_reference(const std::string& vpp, double p_ref_mw) {
        const int k = hub_index(vpp);
        if (k < 0) return false;
        hubs[static_cast<std::size_t>(k)]->set_reference_mw(p_ref_mw);
        return true;
    }
    std::unordered_map<ConnectionId, std::weak_ptr<WsSession>> grid_sessions;
    std::vector<std::string> latest_state;  // per hub, for a grid side that connects late
    void accept();
    void schedule_period(std::size_t hub, int period);
    // Sends what the hubs have for other connections: lockstep decisions, and VPP states
    // for the grid side.
    void dispatch(AddressedReplies& replies);
    void publish();
    void send_to_grid(const std::string& frame);
    // One frame from the grid side; returns the reply frame ("" for none).
    std::string on_grid_frame(ConnectionId c, std::string_view text, bool* welcomed);
    std::string state_json() const;
    std::string handle_http(const http::request<http::string_body>& req, http::status* status);
};

// One device or emulator connection.
class VppServer::Impl::WsSession : public std::enable_shared_from_this<WsSession> {
  public:
    WsSession(Impl& server, tcp::socket socket, ConnectionId id, bool grid)
        : server_(server), ws_(std::move(socket)), id_(id), grid_(grid) {
        tokens_ = server.options.max_messages_per_s;
        last_refill_ = std::chrono::steady_clock::now();
    }
    void run(http::request<http::string_body> req) {
        websocket::stream_base::timeout t{};
        t.handshake_timeout = seconds(server_.options.io_timeout_s);
        t.idle_timeout = seconds(server_.options.io_timeout_s);
        t.keep_alive_pings = false;
        ws_.set_option(t);
        ws_.read_message_max(server_.options.max_message_bytes);
        ws_.async_accept(req, [self = shared_from_this()](beast::error_code ec) {
            if (ec) return self->closed(ec);
            self->read();
        });
    }
    void close() {
        beast::error_code ec;
        beast::get_lowest_layer(ws_).socket().close(ec);
    }
    void send(std::string frame) {
        if (closed_) return;
        queued_bytes_ += frame.size();
        queue_.push_back(std::move(frame));
        if (!writing_) write();
    }

  private:
    void read() {
        reading_ = true;
        ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
            self->reading_ = false;
            if (ec) return self->closed(ec);
            self->on_frame();
        });
    }
    // Token bucket: max_messages_per_s with a burst of one second's worth.
    bool admit(std::size_t items) {
        const auto now = std::chrono::steady_clock::now();
        const double rate = server_.options.max_messages_per_s;
        tokens_ = std::min(
            rate, tokens_ + rate * std::chrono::duration<double>(now - last_refill_).count());
        last_refill_ = now;
        if (tokens_ < static_cast<double>(items)) return false;
        tokens_ -= static_cast<double>(items);
        return true;
    }
    void on_frame() {
        const std::string_view text(static_cast<const char*>(buffer_.data().data()),
                                    buffer_.size());
        ++server_.counters.frames;
        if (grid_) {
            bool welcomed = false;
            std::string reply = server_.on_grid_frame(id_, text, &welcomed);
            buffer_.consume(buffer_.size());
            if (!reply.empty()) send(std::move(reply));
            if (welcomed) {
                server_.grid_sessions[id_] = weak_from_this();
                for (const auto& state : server_.latest_state)
                    if (!state.empty()) send(state);
            }
            server_.publish();
            if (queued_bytes_ <= kMaxQueuedBytes) read();
            return;
        }
        replies_.clear();
        const ParsedFrame frame = parse_device_frame(text, server_.options.max_batch_items);
        server_.counters.items += static_cast<std::int64_t>(frame.items.size());
        DeviceHub* hub = hub_ >= 0 ? server_.hubs[static_cast<std::size_t>(hub_)].get()
                                   : server_.hubs.front().get();
        if (!admit(frame.items.size())) {
            ++server_.counters.rate_limited_frames;
            hub->refuse({ErrorCode::kRateLimited,
                         fmt::format("more than {} messages per second on this connection",
                                     server_.options.max_messages_per_s)},
                        replies_);
        } else {
            const double t = server_.now_s();
            for (const auto& item : frame.items) {
                if (const auto* e = std::get_if<ProtocolError>(&item)) {
                    hub->refuse(*e, replies_);
                    continue;
                }
                const auto& m = std::get<DeviceMessage>(item);
                if (const auto* h = std::get_if<Hello>(&m)) {
                    const int k = server_.hub_index(h->vpp);
                    if (k < 0 || (hub_ >= 0 && k != hub_)) {
                        hub->refuse({k < 0 ? ErrorCode::kUnknownVpp : ErrorCode::kBadMessage,
                                     k < 0 ? fmt::format("no VPP '{}' here", h->vpp)
                                           : std::string("a connection serves one VPP"),
                                     h->device},
                                    replies_);
                        continue;
                    }
                    hub_ = k;
                    hub = server_.hubs[static_cast<std::size_t>(k)].get();
                }
                hub->handle(id_, m, t, replies_);
            }
        }
        buffer_.consume(buffer_.size());
        if (!replies_.empty()) send(encode_frame(replies_, frame.batch));
        // In lockstep a refused report or request leaves its step incomplete for ever: the
        // grid side is told why instead of waiting out its timeout.
        if (hub->options().lockstep && hub_ >= 0)
            for (const auto& r : replies_)
                if (const auto* e = std::get_if<ProtocolError>(&r)) {
                    server_.send_to_grid(encode_grid_error(fmt::format(
                        "lockstep cannot go on: the server refused a device message ({}: {})",
                        to_string(e->code), e->message)));
                    break;
                }
        server_.publish();
        if (queued_bytes_ <= kMaxQueuedBytes) read();
    }
    void write() {
        writing_ = true;
        ws_.text(true);
        ws_.async_write(asio::buffer(queue_.front()), [self = shared_from_this()](
                                                          beast::error_code ec, std::size_t) {
            self->writing_ = false;
            if (ec) return self->closed(ec);
            self->queued_bytes_ -= self->queue_.front().size();
            self->queue_.pop_front();
            if (!self->queue_.empty()) self->write();
            if (!self->reading_ && self->queued_bytes_ <= kMaxQueuedBytes && !self->closed_)
                self->read();
        });
    }
    void closed(beast::error_code ec) {
        if (closed_) return;
        closed_ = true;
        if (ec == websocket::error::message_too_big) ++server_.counters.oversize_closes;
        if (ec == beast::error::timeout) ++server_.counters.timeouts;
        for (auto& h : server_.hubs) h->connection_closed(id_, server_.now_s());
        --server_.counters.connections_open;
        server_.sessions.erase(id_);
        server_.grid_sessions.erase(id_);
        server_.publish();
    }

    Impl& server_;
    websocket::stream<beast::tcp_stream> ws_;
    ConnectionId id_;
    bool grid_ = false;  // the grid side (/ws/grid), not devices
    int hub_ = -1;
    beast::flat_buffer buffer_;
    std::vector<ServerMessage> replies_;
    std::deque<std::string> queue_;
    std::size_t queued_bytes_ = 0;
    bool writing_ = false, reading_ = false, closed_ = false;
    double tokens_ = 0.0;
    std::chrono::steady_clock::time_point last_refill_;
};

// A plain HTTP connection: the operator API, or the upgrade to a device WebSocket.
class VppServer::Impl::HttpSession : public std::enable_shared_from_this<HttpSession> {
  public:
    HttpSession(Impl& server, tcp::socket socket) : server_(server), stream_(std::move(socket)) {}
    void run() {
        parser_.emplace();
        parser_->body_limit(server_.options.max_message_bytes);
        stream_.expires_after(seconds(server_.options.io_timeout_s));
        http::async_read(stream_, buffer_, *parser_,
                         [self = shared_from_this()](beast::error_code ec, std::size_t) {
                             self->on_request(ec);
                         });
    }

  private:
    void on_request(beast::error_code ec) {
        if (ec) {
            if (ec == beast::error::timeout) ++server_.counters.timeouts;
            if (ec != http::error::end_of_stream) ++server_.counters.http_errors;
            return finish();
        }
        auto req = parser_->release();
        if (websocket::is_upgrade(req)) {
            if (req.target() != "/ws/device" && req.target() != "/ws/grid") {
                ++server_.counters.http_errors;
                return finish();
            }
            stream_.expires_never();
            const ConnectionId id = server_.next_id++;
            auto ws = std::make_shared<WsSession>(server_, stream_.release_socket(), id,
                                                  req.target() == "/ws/grid");
            server_.sessions[id] = ws;
            ++server_.counters.connections_open;
            ws->run(std::move(req));
            return;
        }
        ++server_.counters.http_requests;
        http::status status = http::status::ok;
        const std::string body = server_.handle_http(req, &status);
        if (status != http::status::ok) ++server_.counters.http_errors;
        auto res = std::make_shared<http::response<http::string_body>>(status, req.version());
        res->set(http::field::content_type, "application/json");
        res->keep_alive(req.keep_alive());
        res->body() = body;
        res->prepare_payload();
        http::async_write(stream_, *res,
                          [self = shared_from_this(), res](beast::error_code wec, std::size_t) {
                              if (wec || !res->keep_alive()) return self->finish();
                              self->run();
                          });
    }
    void finish() {
        beast::error_code ec;
        stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
        stream_.close();
    }
    Impl& server_;
    beast::tcp_stream stream_;
    beast::flat_buffer buffer_;
    std::optional<http::request_parser<http::string_body>> parser_;
};

void VppServer::Impl::accept() {
    acceptor.async_accept([this](beast::error_code ec, tcp::socket socket) {
        if (ec) {
            if (ec == asio::error::operation_aborted) return;
        } else if (static_cast<std::size_t>(counters.connections_open) >= options.max_connections) {
            ++counters.connections_refused;
            socket.close(ec);
        } else {
            ++counters.connections_accepted;
            std::make_shared<HttpSession>(*this, std::move(socket))->run();
        }
        accept();
    });
}

void VppServer::Impl::schedule_period(std::size_t hub, int period) {
    // Absolute deadlines, so periods do not drift with the handler's latency.
    const double step_s = hubs[hub]->options().step_s;
    auto& timer = *period_timers[hub];
    timer.expires_at(t0 + seconds(step_s * period / options.speed));
    timer.async_wait([this, hub, period](beast::error_code ec) {
        if (ec) return;
        hubs[hub]->begin_period(now_s());
        publish();
        schedule_period(hub, period + 1);
    });
}

void VppServer::Impl::dispatch(AddressedReplies& replies) {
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
        if (auto session = it->second.lock()) session->send(encode_frame(batch, true));
    }
    replies.clear();
}

void VppServer::Impl::send_to_grid(const std::string& frame) {
    for (auto& [id, weak] : grid_sessions)
        if (auto session = weak.lock()) session->send(frame);
}

void VppServer::Impl::publish() {
    AddressedReplies replies;
    for (auto& h : hubs) {
        if (h->options().lockstep) h->flush_waiting_reference(now_s(), replies);
        for (const auto& p : h->take_published()) {
            latest_state[static_cast<std::size_t>(&h - hubs.data())] =
                encode_vpp_state(h->options().vpp, p.step, p.report);
            send_to_grid(latest_state[static_cast<std::size_t>(&h - hubs.data())]);
        }
    }
    dispatch(replies);
}

std::string VppServer::Impl::on_grid_frame(ConnectionId c, std::string_view text, bool* welcomed) {
    GridMessage m;
    std::string why;
    if (!parse_grid_message(text, &m, &why)) return encode_grid_error(why);
    if (m.type == GridMessage::Type::kHello) {
        if (!options.operator_token.empty() && m.token != options.operator_token)
            return encode_grid_error("grid_hello without the operator token");
        *welcomed = true;
        std::vector<std::string> names;
        for (const auto& h : hubs) names.push_back(h->options().vpp);
        return encode_grid_welcome(names, hubs.front()->options().lockstep);
    }
    if (!grid_sessions.count(c)) return encode_grid_error("say grid_hello first");
    const int k = hub_index(m.vpp);
    if (k < 0) return encode_grid_error(fmt::format("no VPP '{}' here", m.vpp));
    DeviceHub& hub = *hubs[static_cast<std::size_t>(k)];
    if (!hub.options().lockstep) {
        hub.set_reference_mw(m.p_ref_mw);
        return "";
    }
    AddressedReplies replies;
    if (!hub.lockstep_reference(m.step, m.p_ref_mw, now_s(), replies))
        return encode_grid_error(fmt::format("reference for step {} out of turn", m.step));
    dispatch(replies);
    return "";
}

std::string VppServer::Impl::state_json() const {
    nlohmann::ordered_json j;
    j["protocol"] = kProtocolVersion;
    j["t_s"] = now_s();
    auto& s = j["server"];
    s["connections_open"] = counters.connections_open;
    s["connections_accepted"] = counters.connections_accepted;
    s["connections_refused"] = counters.connections_refused;
    s["frames"] = counters.frames;
    s["items"] = counters.items;
    s["oversize_closes"] = counters.oversize_closes;
    s["rate_limited_frames"] = counters.rate_limited_frames;
    s["timeouts"] = counters.timeouts;
    s["http_requests"] = counters.http_requests;
    s["http_errors"] = counters.http_errors;
    for (const auto& h : hubs) {
        auto& v = j["vpp"][h->options().vpp];
        const HubState st = h->state(now_s());
        v["p_mw"] = st.p_mw;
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
        const HubCounters& c = h->counters();
        auto& k = v["counters"];
        k["hellos"] = c.hellos;
        k["requests"] = c.requests;
        k["requests_decided"] = c.requests_decided;
        k["grants"] = c.grants;
        k["denies"] = c.denies;
        k["statuses"] = c.statuses;
        k["periods"] = c.periods;
        k["steps_published"] = c.steps_published;
        k["request_to_decision_p50_ms"] = core::percentile(h->decision_latency_ms(), 0.5);
        k["request_to_decision_p99_ms"] = core::percentile(h->decision_latency_ms(), 0.99);
        k["errors"] = c.errors;
        for (int e = 0; e <= static_cast<int>(ErrorCode::kUnknownVpp); ++e)
            k["errors_by_code"][to_string(static_cast<ErrorCode>(e))] = c.errors_by_code[e];
        k["packets_active"] = c.packets_active;
        k["packets_completed"] = c.packets_completed;
        k["packets_opted_out"] = c.packets_opted_out;
        k["packets_lost"] = c.packets_lost;
    }
    return j.dump(2) + "\n";
}

std::string VppServer::Impl::handle_http(const http::request<http::string_body>& req,
                                         http::status* status) {
    auto error = [&](http::status st, const std::string& why) {
        *status = st;
        return nlohmann::json{{"error", why}}.dump() + "\n";
    };
    const std::string target(req.target());
    if (req.method() == http::verb::get && target == "/healthz") return "{\"ok\":true}\n";
    if (req.method() == http::verb::get && target == "/api/state") return state_json();
    if (req.method() == http::verb::post && target == "/api/control") {
        // An operator's command for the grid process: checked here, applied there.
        if (!options.operator_token.empty() &&
            req[http::field::authorization] != "Bearer " + options.operator_token)
            return error(http::status::unauthorized, "operator token required");
        std::string why;
        if (nlohmann::json::parse(req.body(), nullptr, false).is_discarded())
            return error(http::status::bad_request, "the body must be JSON");
        if (options.check_command && !options.check_command(req.body(), &why))
            return error(http::status::bad_request, why);
        if (grid_sessions.empty())
            return error(http::status::conflict, "no grid process is connected");
        send_to_grid(encode_grid_control(req.body()));
        return nlohmann::json{{"ok", true}, {"forwarded_to", grid_sessions.size()}}.dump() + "\n";
    }
    if (req.method() == http::verb::post && target == "/api/reference") {
        if (!options.operator_token.empty() &&
            req[http::field::authorization] != "Bearer " + options.operator_token)
            return error(http::status::unauthorized, "operator token required");
        const auto j = nlohmann::json::parse(req.body(), nullptr, false);
        if (j.is_discarded() || !j.is_object())
            return error(http::status::bad_request, "the body must be a JSON object");
        const auto p = j.find("p_ref_mw");
        if (p == j.end() || !p->is_number() || !std::isfinite(p->get<double>()) ||
            std::abs(p->get<double>()) > 1e5)
            return error(http::status::bad_request, "'p_ref_mw' must be a number in [-1e5, 1e5]");
        const auto v = j.find("vpp");
        const std::string vpp = v != j.end() && v->is_string() ? v->get<std::string>() : "";
        if (!set_reference(vpp, p->get<double>()))
            return error(http::status::not_found, fmt::format("no VPP '{}' here", vpp));
        return nlohmann::json{{"ok", true}}.dump() + "\n";
    }
    return error(http::status::not_found,
                 fmt::format("no route {} {}", std::string(req.method_string()), target));
}

VppServer::VppServer(const VppServerOptions& options,
                     const std::vector<const pem::Coordinator*>& warm)
    : impl_(std::make_unique<Impl>()) {
    core::require_valid(options, "vpp server");
    impl_->options = options;
    for (std::size_t i = 0; i < options.vpps.size(); ++i) {
        const auto& v = options.vpps[i];
        impl_->hubs.push_back(std::make_unique<DeviceHub>(v));
        if (i < warm.size() && warm[i] != nullptr) impl_->hubs.back()->warm_start(*warm[i]);
        impl_->period_timers.push_back(std::make_unique<asio::steady_timer>(impl_->ioc));
        impl_->latest_state.emplace_back();
    }
}

VppServer::~VppServer() {
    stop();
}

void VppServer::start() {
    auto& im = *impl_;
    if (im.started) return;
    beast::error_code ec;
    const auto address = asio::ip::make_address(im.options.address, ec);
    if (ec)
        throw core::ConfigError(fmt::format("vpp server: bad address '{}'", im.options.address));
    const tcp::endpoint ep(address, im.options.port);
    im.acceptor.open(ep.protocol(), ec);
    if (!ec) im.acceptor.set_option(asio::socket_base::reuse_address(true), ec);
    if (!ec) im.acceptor.bind(ep, ec);
    if (!ec) im.acceptor.listen(asio::socket_base::max_listen_connections, ec);
    if (ec)
        throw core::IoError(fmt::format("vpp server: cannot listen on {}:{}: {}",
                                        im.options.address, im.options.port, ec.message()));
    im.bound_port = im.acceptor.local_endpoint().port();
    im.t0 = std::chrono::steady_clock::now();
    im.accept();
    for (std::size_t h = 0; h < im.hubs.size(); ++h)
        if (!im.hubs[h]->options().lockstep) im.schedule_period(h, 1);
    im.started = true;
    im.thread = std::thread([&im] { im.ioc.run(); });
}

void VppServer::stop() {
    auto& im = *impl_;
    if (!im.started || im.stopped) return;
    im.stopped = true;
    asio::post(im.ioc, [&im] {
        beast::error_code ec;
        im.acceptor.close(ec);
        for (auto& t : im.period_timers) t->cancel();
        for (auto& [id, s] : im.sessions)
            if (auto p = s.lock()) p->close();
        // HTTP sessions still waiting for a request are not tracked: stop the loop rather
        // than wait out their timeouts. Their handlers are destroyed with the context.
        asio::post(im.ioc, [&im] { im.ioc.stop(); });
    });
    im.thread.join();
}

std::uint16_t VppServer::port() const {
    return impl_->bound_port;
}

namespace {
template <typename F>
auto on_network_thread(asio::io_context& ioc, bool running, F f) -> decltype(f()) {
    if (!running) return f();
    std::packaged_task<decltype(f())()> task(std::move(f));
    auto result = task.get_future();
    asio::post(ioc, [&task] { task(); });
    return result.get();
}
}  // namespace

std::string VppServer::state_json() {
    auto& im = *impl_;
    return on_network_thread(im.ioc, im.started && !im.stopped, [&im] { return im.state_json(); });
}

bool VppServer::set_reference(const std::string& vpp, double p_ref_mw) {
    auto& im = *impl_;
    return on_network_thread(im.ioc, im.started && !im.stopped,
                             [&im, vpp, p_ref_mw] { return im.set_reference(vpp, p_ref_mw); });
}

}  // namespace packetgrid::net
