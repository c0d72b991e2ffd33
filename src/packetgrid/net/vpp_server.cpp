// SPDX-License-Identifier: MIT
#include "packetgrid/net/vpp_server.hpp"

#include <future>
#include <thread>

#include "packetgrid/core/options.hpp"
#include "packetgrid/core/speed.hpp"
#include "packetgrid/net/detail/server_core.hpp"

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
    if (role == HubRole::kShard && !ShardPlace{shard, shards}.is_valid(why)) return false;
    PG_CHECK_OPTION(why, shards, shards >= 1 && shards <= 1024);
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
    PG_CHECK_OPTION(why, speed, core::is_valid_speed(speed));
    if (sharded() && !nats.is_valid(why)) return false;
    // Device links through the broker are a shard's.
    PG_CHECK_OPTION(why, devices_over_broker, !devices_over_broker || role == HubRole::kShard);
    return true;
}

struct VppServer::Impl {
    detail::ServerCore core;
    std::thread thread;
    bool started = false, stopped = false;
    std::uint16_t bound_port = 0;
    Impl(const VppServerOptions& o, const std::vector<const pem::Coordinator*>& warm)
        : core(o, warm) {}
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
    im.bound_port = im.core.port();
    im.started = true;
    im.thread = std::thread([&im] { im.core.run(); });
}

void VppServer::stop() {
    auto& im = *impl_;
    if (!im.started || im.stopped) return;
    im.stopped = true;
    im.core.stop();
    im.thread.join();
}

std::uint16_t VppServer::port() const {
    return impl_->bound_port;
}

std::string VppServer::failure() const {
    return impl_->core.failure();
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
    return on_network_thread(im.core.ioc(), im.started && !im.stopped && !im.core.ioc().stopped(),
                             [&im] { return im.core.state_json(); });
}

bool VppServer::set_reference(const std::string& vpp, double p_ref_mw) {
    auto& im = *impl_;
    return on_network_thread(im.core.ioc(), im.started && !im.stopped && !im.core.ioc().stopped(),
                             [&im, vpp, p_ref_mw] { return im.core.set_reference(vpp, p_ref_mw); });
}

}  // namespace packetgrid::net
