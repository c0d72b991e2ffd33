// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the VPP server put together (docs/architecture.md, "The
// server's channels"): its hubs, the channels their peers speak through, the listener that
// routes connections to the channels, the server's clock and timers, its credentials and its
// durable state. Everything here runs on one network thread but open() and stop().

#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "packetgrid/net/detail/api_channel.hpp"
#include "packetgrid/net/detail/broker_channel.hpp"
#include "packetgrid/net/detail/device_channel.hpp"
#include "packetgrid/net/detail/durable_ledger.hpp"
#include "packetgrid/net/detail/grid_channel.hpp"
#include "packetgrid/net/detail/listener.hpp"
#include "packetgrid/net/detail/served_hubs.hpp"
#include "packetgrid/net/detail/server_clock.hpp"
#include "packetgrid/net/detail/ui_channel.hpp"
#include "packetgrid/net/detail/ui_feed.hpp"
#include "packetgrid/net/vpp_server.hpp"

namespace packetgrid::net::detail {

/// An io_context whose handlers not yet run (and the sessions and peers they own) can be
/// destroyed on demand, as its destructor would (Asio's execution_context::shutdown): the
/// server does so while the listener and the channels those sessions report to still exist.
class ServerIoContext : public asio::io_context {
  public:
    using asio::io_context::io_context;
    void destroy_pending_handlers() { shutdown(); }
};

class ServerCore final : public Router {
  public:
    /// Throws core::ConfigError for invalid options, core::IoError for unusable TLS or
    /// credential files.
    ServerCore(const VppServerOptions& options, const std::vector<const pem::Coordinator*>& warm);
    ~ServerCore() override;

    /// Binds, restores the durable state, starts the timers and the channels (a shard's or
    /// an aggregator's broker: BrokerError naming the URL if none answers). Before run().
    void open();
    /// The network thread: runs until stop(); an exception that escapes a handler is counted
    /// and the loop goes on.
    void run();
    /// Stops the broker's reader (from the caller's thread), then, on the network thread,
    /// the timers and channels, writes the state and closes every connection.
    void stop();
    std::uint16_t port() const { return listener_.port(); }
    asio::io_context& ioc() { return ioc_; }

    std::string state_json();
    /// Empty while the server is ready (GET /readyz): serving, and its state, if it has one,
    /// writable; otherwise why not.
    std::string not_ready_because();
    /// Why the server stopped itself (a state it cannot write, a broker lost), once it has;
    /// empty before.
    /// Safe from any thread.
    std::string failure() const;
    bool set_reference(const std::string& vpp, double p_ref_mw);

    // Router
    HttpReply http(const HttpRequestView& r) override;
    Upgrade upgrade(const HttpRequestView& r) override;
    SessionId next_session_id() override { return next_session_id_++; }
    void after_input() override;

  private:
    void make_channels();
    void describe(nlohmann::ordered_json& view);
    void dispatch(Replies& replies);
    std::optional<Role> role_of(std::string_view token) const;
    void fail(const std::string& why);
    void schedule_period(std::size_t hub, std::int64_t period);
    void schedule_tick();
    void schedule_credential_check();

    VppServerOptions options_;
    ServerIoContext ioc_{1};
    ServerClock clock_;
    std::optional<ssl::context> tls_;
    std::unique_ptr<CredentialStore> credential_store_;
    std::int64_t credential_version_ = 0;
    std::shared_ptr<const Credentials> credentials_;
    std::vector<ServedHub> hubs_;
    UiFeed feed_;
    DurableLedger ledger_;
    Listener listener_;
    std::unique_ptr<DeviceChannel> devices_;
    std::unique_ptr<GridChannel> grid_;
    std::unique_ptr<ApiChannel> api_;
    std::unique_ptr<UiChannel> ui_;
    std::unique_ptr<BrokerChannel> broker_;
    std::vector<Channel*> channels_;  // in the order they are offered an upgrade
    asio::steady_timer tick_timer_{ioc_}, credential_timer_{ioc_};
    std::vector<std::unique_ptr<asio::steady_timer>> period_timers_;
    SessionId next_session_id_ = 1;
    // Why the server stopped itself (a state it cannot write): written once, on the network
    // thread, before `failed_` is set; read after it from any thread.
    std::string failure_;
    std::atomic<bool> failed_{false};
    bool stopping_ = false;
};

}  // namespace packetgrid::net::detail
