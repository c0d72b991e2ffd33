// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/server_core.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cstdio>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"
#include "packetgrid/net/detail/server_status.hpp"
#include "packetgrid/net/protocol.hpp"

namespace packetgrid::net::detail {

namespace {

bool is_loopback(const std::string& address) {
    beast::error_code ec;
    const auto a = asio::ip::make_address(address, ec);
    return !ec && a.is_loopback();
}

double wall_now_s() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}

const VppServerOptions& checked(const VppServerOptions& o) {
    core::require_valid(o, "vpp server");
    if (o.tls_cert.empty() && !o.allow_plaintext && !is_loopback(o.address))
        throw core::ConfigError(fmt::format(
            "vpp server: refusing plaintext on {}, which is not loopback: credentials would cross "
            "the network in the clear (give --tls-cert and --tls-key, or --allow-plaintext)",
            o.address));
    if (o.credentials.open_devices && !is_loopback(o.address))
        throw core::ConfigError(
            "vpp server: open devices (no device credentials) on loopback only");
    return o;
}

// The credentials at start-up: the file's, and the principals given with the options.
std::shared_ptr<const Credentials> load_credentials(const VppServerOptions& o,
                                                    CredentialStore* store) {
    auto c = std::make_shared<Credentials>(store ? store->load() : Credentials{});
    c->merge(o.credentials);
    return c;
}

std::vector<DurableVpp> durable_vpps(const std::vector<ServedHub>& hubs) {
    std::vector<DurableVpp> out;
    for (const auto& h : hubs)
        if (h.devices) out.push_back({h.vpp(), h.devices});
    return out;
}

std::optional<ssl::context> tls_context(const VppServerOptions& o) {
    if (o.tls_cert.empty()) return std::nullopt;
    return server_tls_context(o.tls_cert, o.tls_key);
}

ListenerOptions listener_options(const VppServerOptions& o) {
    ListenerOptions l;
    l.address = o.address;
    l.port = o.port;
    l.io_timeout_s = o.io_timeout_s;
    l.max_connections = o.max_connections;
    l.max_body_bytes = o.max_message_bytes;
    l.max_queued_bytes = o.max_queued_bytes;
    l.max_queued_bytes_total = o.max_queued_bytes_total;
    return l;
}

}  // namespace

ServerCore::ServerCore(const VppServerOptions& o, const std::vector<const pem::Coordinator*>& warm)
    : options_(checked(o)),
      clock_(options_.speed),
      tls_(tls_context(options_)),
      credential_store_(options_.credential_file.empty()
                            ? nullptr
                            : std::make_unique<CredentialStore>(options_.credential_file)),
      credential_version_(credential_store_ ? credential_store_->version() : 0),
      credentials_(load_credentials(options_, credential_store_.get())),
      hubs_(make_hubs(options_, credentials_, warm)),
      ledger_(ioc_,
              options_.state_file,
              durable_vpps(hubs_),
              [this](const std::string& why) { fail(why); }),
      listener_(ioc_, listener_options(options_), tls_ ? &*tls_ : nullptr, *this) {
    make_channels();
}

ServerCore::~ServerCore() {
    if (broker_) broker_->close();
    // Before any member goes: a session a handler still owns reports to the listener and
    // its channel's peer as it is destroyed.
    ioc_.destroy_pending_handlers();
}

// The channels of the part this server plays: devices unless it is an aggregator, the grid
// side unless it is a shard, the broker when it is either; the operator's API and the
// dashboard's stream always.
void ServerCore::make_channels() {
    const bool has_devices = options_.role != HubRole::kAggregator;
    const bool has_grid = options_.role != HubRole::kShard;
    auto tell_grid = [this](const std::string& frame) {
        if (grid_) grid_->send_to_grid(frame);
    };
    if (has_devices)
        devices_ = std::make_unique<DeviceChannel>(
            DeviceChannelOptions{options_.max_message_bytes, options_.max_batch_items,
                                 options_.max_messages_per_s, options_.decides_in_lockstep()},
            hubs_, clock_, ledger_, tell_grid);
    auto roles = [this](std::string_view token) { return role_of(token); };
    if (has_grid)
        grid_ = std::make_unique<GridChannel>(hubs_, options_.max_message_bytes, clock_, roles,
                                              feed_, [this](Replies& r) { dispatch(r); });
    ApiChannelParts api;
    api.hubs = &hubs_;
    api.clock = &clock_;
    api.feed = &feed_;
    api.grid = grid_.get();
    api.roles = roles;
    api.state_json = [this] { return state_json(); };
    api.not_ready = [this] { return not_ready_because(); };
    api.check_command = options_.check_command;
    api.web_root = options_.web_root;
    api.tls = tls_.has_value();
    api_ = std::make_unique<ApiChannel>(std::move(api));
    ui_ = std::make_unique<UiChannel>(
        ioc_, *api_, feed_, clock_, options_.max_messages_per_s,
        [this](nlohmann::ordered_json& view) { describe(view); }, grid_.get());
    if (options_.sharded()) {
        BrokerChannelParts b;
        b.ioc = &ioc_;
        b.nats = options_.nats;
        b.hubs = &hubs_;
        b.clock = &clock_;
        b.devices = options_.devices_over_broker ? devices_.get() : nullptr;
        b.dispatch = [this](Replies& r) { dispatch(r); };
        b.next_session_id = [this] { return next_session_id(); };
        b.after_input = [this] { after_input(); };
        b.fail = [this](const std::string& why) { fail(why); };
        broker_ = std::make_unique<BrokerChannel>(std::move(b));
    }
    for (Channel* c : std::initializer_list<Channel*>{devices_.get(), grid_.get(), ui_.get(),
                                                      broker_.get(), api_.get()})
        if (c) channels_.push_back(c);
}

void ServerCore::dispatch(Replies& replies) {
    if (devices_) devices_->dispatch(replies);
}

std::optional<Role> ServerCore::role_of(std::string_view token) const {
    return credentials_->role_of(std::string(token));
}

// The process is to exit non-zero (VppServer::failure): a server that stops serving but
// lives on looks alive to its supervisor, which then never starts it again.
void ServerCore::fail(const std::string& why) {
    if (failed_) return;
    failure_ = why;
    failed_ = true;
    std::fprintf(stderr, "vpp-server: %s; stopping\n", why.c_str());
    ioc_.stop();
}

std::string ServerCore::failure() const {
    return failed_ ? failure_ : std::string();
}

std::string ServerCore::not_ready_because() {
    // Short and without the file's path: /readyz answers anyone; the log has the details.
    if (failed_) return "stopping: its state cannot be written";
    if (stopping_) return "stopping";
    return ledger_.not_writable();
}

void ServerCore::open() {
    listener_.open();
    clock_.start();
    ledger_.restore({wall_now_s(), options_.speed});
    for (std::size_t h = 0; h < hubs_.size(); ++h)
        if (hubs_[h].online) schedule_period(h, 1);
    schedule_tick();
    if (credential_store_) schedule_credential_check();
    for (Channel* c : channels_) c->open();
}

void ServerCore::run() {
    for (;;) {
        try {
            ioc_.run();
            return;
        } catch (const std::exception& e) {
            ++listener_.counters().handler_exceptions;
            std::fprintf(stderr, "vpp-server: a handler threw (%s); carrying on\n", e.what());
        }
    }
}

void ServerCore::stop() {
    if (broker_) broker_->close();
    asio::post(ioc_, [this] {
        stopping_ = true;
        for (auto& t : period_timers_) t->cancel();
        tick_timer_.cancel();
        credential_timer_.cancel();
        for (Channel* c : channels_) c->close();
        if (ledger_.enabled()) ledger_.flush(true);  // everything the last frames changed
        listener_.close();
        // HTTP sessions still waiting for a request are not tracked: stop the loop rather
        // than wait out their timeouts. Their handlers are destroyed with the context.
        asio::post(ioc_, [this] { ioc_.stop(); });
    });
}

HttpReply ServerCore::http(const HttpRequestView& r) {
    for (Channel* c : channels_)
        if (auto reply = c->http(r)) return std::move(*reply);
    return {404, "{\"error\":\"no such route\"}\n"};
}

Upgrade ServerCore::upgrade(const HttpRequestView& r) {
    for (Channel* c : channels_)
        if (Upgrade u = c->upgrade(r); u.mine()) return u;
    Upgrade refused;
    const char* why = "no such route";
    if (r.target == "/ws/device" && !devices_)
        why = "this server is an aggregator: devices connect to its shards";
    else if (r.target == "/ws/grid" && !grid_)
        why = "this server is a shard: the grid side connects to its aggregator";
    refused.refusal = HttpReply{404, fmt::format("{{\"error\":\"{}\"}}\n", why)};
    return refused;
}

void ServerCore::after_input() {
    for (Channel* c : channels_) c->drain();
}

void ServerCore::schedule_period(std::size_t hub, std::int64_t period) {
    if (period_timers_.size() < hubs_.size()) period_timers_.resize(hubs_.size());
    auto& timer = period_timers_[hub];
    if (!timer) timer = std::make_unique<asio::steady_timer>(ioc_);
    // Absolute deadlines, so periods do not drift with the handler's latency.
    timer->expires_at(clock_.at(hubs_[hub].hub->options().step_s * static_cast<double>(period)));
    timer->async_wait([this, hub, period](beast::error_code ec) {
        if (ec) return;
        hubs_[hub].online->begin_period(clock_.now_s());
        after_input();
        ledger_.flush(true);  // one transaction per period: packets completed, marks, counters
        schedule_period(hub, period + 1);
    });
}

void ServerCore::schedule_tick() {
    tick_timer_.expires_after(std::chrono::milliseconds(100));
    tick_timer_.async_wait([this](beast::error_code ec) {
        if (ec) return;
        Replies replies;
        for (auto& h : hubs_)
            if (h.timed) h.timed->tick(clock_.now_s(), replies);
        dispatch(replies);
        after_input();
        schedule_tick();
    });
}

void ServerCore::schedule_credential_check() {
    credential_timer_.expires_after(std::chrono::seconds(1));
    credential_timer_.async_wait([this](beast::error_code ec) {
        if (ec) return;
        try {
            const std::int64_t v = credential_store_->version();
            if (v != credential_version_) {
                credential_version_ = v;
                credentials_ = load_credentials(options_, credential_store_.get());
                for (auto& h : hubs_)
                    if (h.devices) h.devices->set_credentials(credentials_);
            }
        } catch (const core::Error& e) {
            std::fprintf(stderr, "vpp-server: credentials not reread: %s\n", e.what());
        }
        schedule_credential_check();
    });
}

void ServerCore::describe(nlohmann::ordered_json& view) {
    const double t = clock_.now_s();
    for (const auto& h : hubs_) view["vpp"][h.vpp()] = hub_json(*h.hub, t);
    view["server"] = server_json({listener_.counters(), devices_.get(), &ledger_, broker_.get()});
}

std::string ServerCore::state_json() {
    nlohmann::ordered_json j;
    const double t = clock_.now_s();
    j["protocol"] = kProtocolVersion;
    j["t_s"] = t;
    j["tls"] = tls_.has_value();
    j["server"] = server_json({listener_.counters(), devices_.get(), &ledger_, broker_.get()});
    std::int64_t recovered = 0;
    for (const auto& h : hubs_) recovered += h.hub->counters().recovered_packets;
    j["recovery"] = {{"restored", ledger_.restored()},
                     {"downtime_s", ledger_.downtime_s()},
                     {"recovered_packets", recovered}};
    if (broker_) {
        nlohmann::ordered_json b;
        broker_->describe(b);
        if (!b.is_null()) j["broker"] = std::move(b);
    }
    for (const auto& h : hubs_) j["vpp"][h.vpp()] = hub_json(*h.hub, t);
    return j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
}

bool ServerCore::set_reference(const std::string& vpp, double p_ref_mw) {
    return api_->set_reference(vpp, p_ref_mw) == ReferenceOutcome::kApplied;
}

}  // namespace packetgrid::net::detail
