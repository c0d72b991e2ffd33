// SPDX-License-Identifier: MIT
#include "packetgrid/net/vpp_server.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <future>
#include <nlohmann/json.hpp>
#include <thread>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"
#include "packetgrid/core/percentile.hpp"
#include "packetgrid/net/detail/server_sessions.hpp"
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
    const bool tls = !tls_cert.empty();
    PG_CHECK_OPTION(why, tls, tls == !tls_key.empty());
    PG_CHECK_OPTION(why, max_message_bytes,
                    max_message_bytes >= 1024 && max_message_bytes <= (64u << 20));
    PG_CHECK_OPTION(why, max_batch_items, max_batch_items >= 1);
    PG_CHECK_OPTION(why, max_messages_per_s, max_messages_per_s > 0.0);
    PG_CHECK_OPTION(why, max_connections, max_connections >= 1);
    PG_CHECK_OPTION(why, max_queued_bytes, max_queued_bytes >= 4096);
    PG_CHECK_OPTION(why, max_queued_bytes_total, max_queued_bytes_total >= max_queued_bytes);
    PG_CHECK_OPTION(why, io_timeout_s, io_timeout_s > 0.0 && io_timeout_s <= 3600.0);
    PG_CHECK_OPTION(why, speed, sim::is_valid_speed(speed));
    if (sharded() && !nats.is_valid(why)) return false;
    // A sharded VPP's hubs are of one kind per process: shards or aggregators.
    for (const auto& v : vpps) {
        const bool same_role = v.role == vpps.front().role;
        PG_CHECK_OPTION(why, same_role, same_role);
    }
    return true;
}

bool VppServerOptions::sharded() const {
    return std::any_of(vpps.begin(), vpps.end(),
                       [](const DeviceHubOptions& v) { return v.role != HubRole::kWhole; });
}

namespace detail {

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

// The credentials at start-up: the file's, and the principals given with the options.
std::shared_ptr<const Credentials> load_credentials(const VppServerOptions& o,
                                                    CredentialStore* store) {
    auto c = std::make_shared<Credentials>(store ? store->load() : Credentials{});
    c->merge(o.credentials);
    return c;
}

}  // namespace

ServerCore::ServerCore(const VppServerOptions& o, const std::vector<const pem::Coordinator*>& warm)
    : options(core::require_valid(o, "vpp server")) {
    if (!options.tls_cert.empty())
        tls.emplace(server_tls_context(options.tls_cert, options.tls_key));
    if (!tls && !options.allow_plaintext && !is_loopback(options.address))
        throw core::ConfigError(fmt::format(
            "vpp server: refusing plaintext on {}, which is not loopback: credentials would cross "
            "the network in the clear (give --tls-cert and --tls-key, or --allow-plaintext)",
            options.address));
    if (options.credentials.open_devices && !is_loopback(options.address))
        throw core::ConfigError(
            "vpp server: open devices (no device credentials) on loopback only");
    if (!options.credential_file.empty()) {
        credential_store = std::make_unique<CredentialStore>(options.credential_file);
        credential_version = credential_store->version();
    }
    credentials = load_credentials(options, credential_store.get());
    if (!options.state_file.empty()) state = std::make_unique<StateStore>(options.state_file);
    for (std::size_t i = 0; i < options.vpps.size(); ++i) {
        DeviceHubOptions h = options.vpps[i];
        h.credentials = credentials;
        hubs.push_back(std::make_unique<DeviceHub>(h));
        if (i < warm.size() && warm[i] != nullptr) hubs.back()->warm_start(*warm[i]);
        period_timers.push_back(std::make_unique<asio::steady_timer>(ioc));
        latest_state.emplace_back();
    }
}

int ServerCore::hub_index(const std::string& vpp) const {
    if (vpp.empty()) return 0;
    for (std::size_t i = 0; i < hubs.size(); ++i)
        if (hubs[i]->options().vpp == vpp) return static_cast<int>(i);
    return -1;
}

void ServerCore::fail(const std::string& why) {
    failure = why;
    std::fprintf(stderr, "vpp-server: %s; stopping\n", why.c_str());
    ioc.stop();
}

void ServerCore::restore_state() {
    if (!state) return;
    const StateStore::Saved saved = state->load(base);
    for (auto& h : hubs) {
        const auto it = saved.hubs.find(h->options().vpp);
        if (it == saved.hubs.end()) continue;
        h->restore(it->second, 0.0);
        restored = true;
    }
    if (restored) downtime_s = base.t0_wall_s - saved.saved_at_wall_s;
}

void ServerCore::open() {
    beast::error_code ec;
    const auto address = asio::ip::make_address(options.address, ec);
    if (ec) throw core::ConfigError(fmt::format("vpp server: bad address '{}'", options.address));
    const tcp::endpoint ep(address, options.port);
    acceptor.open(ep.protocol(), ec);
    if (!ec) acceptor.set_option(asio::socket_base::reuse_address(true), ec);
    if (!ec) acceptor.bind(ep, ec);
    if (!ec) acceptor.listen(asio::socket_base::max_listen_connections, ec);
    if (ec)
        throw core::IoError(fmt::format("vpp server: cannot listen on {}:{}: {}", options.address,
                                        options.port, ec.message()));
    t0 = std::chrono::steady_clock::now();
    base = {wall_now_s(), options.speed};
    restore_state();
    accept();
    for (std::size_t h = 0; h < hubs.size(); ++h)
        if (!hubs[h]->options().lockstep) schedule_period(h, 1);
    schedule_tick();
    if (credential_store) schedule_credential_check();
    if (options.sharded()) open_broker();
}

void ServerCore::accept() {
    acceptor.async_accept([this](beast::error_code ec, tcp::socket socket) {
        if (ec == asio::error::operation_aborted) return;
        if (ec) {
            // Out of descriptors (EMFILE) and the like: wait before trying again rather than
            // spin on an error that persists.
            ++counters.accept_errors;
            accept_retry.expires_after(std::chrono::milliseconds(100));
            accept_retry.async_wait([this](beast::error_code e) {
                if (!e) accept();
            });
            return;
        }
        if (static_cast<std::size_t>(counters.connections_open) >= options.max_connections) {
            ++counters.connections_refused;
            socket.close(ec);
        } else {
            ++counters.connections_accepted;
            socket.set_option(tcp::no_delay(true), ec);
            start_connection(*this, std::move(socket));
        }
        accept();
    });
}

void ServerCore::schedule_period(std::size_t hub, std::int64_t period) {
    // Absolute deadlines, so periods do not drift with the handler's latency.
    const double step_s = hubs[hub]->options().step_s;
    auto& timer = *period_timers[hub];
    timer.expires_at(t0 + seconds(step_s * static_cast<double>(period) / options.speed));
    timer.async_wait([this, hub, period](beast::error_code ec) {
        if (ec) return;
        hubs[hub]->begin_period(now_s());
        publish();
        flush(true);  // one transaction per period: packets completed, marks, counters
        schedule_period(hub, period + 1);
    });
}

void ServerCore::schedule_tick() {
    tick_timer.expires_after(std::chrono::milliseconds(100));
    tick_timer.async_wait([this](beast::error_code ec) {
        if (ec) return;
        for (auto& h : hubs) h->tick(now_s());
        publish();
        send_ui_frames();
        schedule_tick();
    });
}

void ServerCore::schedule_credential_check() {
    credential_timer.expires_after(std::chrono::seconds(1));
    credential_timer.async_wait([this](beast::error_code ec) {
        if (ec) return;
        try {
            const std::int64_t v = credential_store->version();
            if (v != credential_version) {
                credential_version = v;
                credentials = load_credentials(options, credential_store.get());
                for (auto& h : hubs) h->set_credentials(credentials);
            }
        } catch (const core::Error& e) {
            std::fprintf(stderr, "vpp-server: credentials not reread: %s\n", e.what());
        }
        schedule_credential_check();
    });
}

}  // namespace detail
}  // namespace packetgrid::net

namespace packetgrid::net {

struct VppServer::Impl {
    detail::ServerCore core;
    std::thread thread;
    bool started = false, stopped = false;
    std::uint16_t bound_port = 0;
    Impl(const VppServerOptions& o, const std::vector<const pem::Coordinator*>& warm)
        : core(o, warm) {}
    // The network thread: an exception that escapes a handler is counted and the loop goes
    // on (every handler also catches its own; this is the last line).
    void run() {
        for (;;) {
            try {
                core.ioc.run();
                return;
            } catch (const std::exception& e) {
                ++core.counters.handler_exceptions;
                std::fprintf(stderr, "vpp-server: a handler threw (%s); carrying on\n", e.what());
            }
        }
    }
};

VppServer::VppServer(const VppServerOptions& options,
                     const std::vector<const pem::Coordinator*>& warm)
    : impl_(std::make_unique<Impl>(options, warm)) {}

VppServer::~VppServer() {
    stop();
}

void VppServer::start() {
    auto& im = *impl_;
    if (im.started) return;
    im.core.open();
    im.bound_port = im.core.acceptor.local_endpoint().port();
    im.started = true;
    im.thread = std::thread([&im] { im.run(); });
}

void VppServer::stop() {
    auto& im = *impl_;
    if (!im.started || im.stopped) return;
    im.stopped = true;
    auto& c = im.core;
    c.close_broker();
    asio::post(c.ioc, [&c] {
        beast::error_code ec;
        c.acceptor.close(ec);
        for (auto& t : c.period_timers) t->cancel();
        c.tick_timer.cancel();
        c.credential_timer.cancel();
        c.accept_retry.cancel();
        if (c.state) c.flush(true);  // everything the last frames changed
        for (auto& [id, s] : c.sessions)
            if (auto p = s.lock()) p->close();
        // HTTP sessions still waiting for a request are not tracked: stop the loop rather
        // than wait out their timeouts. Their handlers are destroyed with the context.
        asio::post(c.ioc, [&c] { c.ioc.stop(); });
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
    return on_network_thread(im.core.ioc, im.started && !im.stopped && !im.core.ioc.stopped(),
                             [&im] { return im.core.state_json(); });
}

bool VppServer::set_reference(const std::string& vpp, double p_ref_mw) {
    auto& im = *impl_;
    return on_network_thread(im.core.ioc, im.started && !im.stopped && !im.core.ioc.stopped(),
                             [&im, vpp, p_ref_mw] { return im.core.set_reference(vpp, p_ref_mw); });
}

}  // namespace packetgrid::net
