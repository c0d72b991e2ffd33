// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the VPP server's listening socket and its connections, over
// plain TCP or TLS. An HTTP connection's requests go to the router (the server), which gives
// each to the channel whose route it is; an upgrade to a WebSocket becomes a session that
// carries the frames of the channel's peer. Every socket operation has a timeout; the bytes
// queued for slow readers are bounded per connection and in all. No exception leaves a
// handler: each is caught at the session's boundary, counted, and the connection closed.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>

#include "packetgrid/net/detail/channel.hpp"
#include "packetgrid/net/detail/tls.hpp"

namespace packetgrid::net::detail {

/// What the listener asks of the server it listens for.
class Router {
  public:
    virtual ~Router() = default;
    /// An HTTP request (not an upgrade): the reply of the channel whose route it is.
    virtual HttpReply http(const HttpRequestView& r) = 0;
    /// A WebSocket upgrade: the channel's peer for it, or its refusal (never "not mine": the
    /// router refuses a target no channel takes).
    virtual Upgrade upgrade(const HttpRequestView& r) = 0;
    /// A session id unique in the server (the broker's device links draw from it too).
    virtual SessionId next_session_id() = 0;
    /// After every frame a session handled, and every session closed.
    virtual void after_input() = 0;
};

struct ListenerOptions {
    std::string address = "127.0.0.1";
    std::uint16_t port = 0;
    double io_timeout_s = 30.0;
    std::size_t max_connections = 20000;
    std::size_t max_body_bytes = 1 << 20;
    std::size_t max_queued_bytes = 4u << 20, max_queued_bytes_total = 256u << 20;
};

/// The connections' counters (the server's "server" section of /api/state).
struct ListenerCounters {
    std::int64_t connections_accepted = 0, connections_refused = 0, connections_open = 0;
    std::int64_t frames = 0;
    std::int64_t oversize_closes = 0, timeouts = 0;
    std::int64_t http_requests = 0, http_errors = 0;
    /// Connections closed for not reading their replies; TLS handshakes that failed; accept
    /// errors (out of descriptors); exceptions caught at a session's boundary.
    std::int64_t slow_consumer_closes = 0, tls_failures = 0, accept_errors = 0;
    std::int64_t handler_exceptions = 0;
};

class Listener {
  public:
    /// `tls`: serve TLS only (null: plaintext). Both must outlive the listener.
    Listener(asio::io_context& ioc, const ListenerOptions& o, ssl::context* tls, Router& router);
    ~Listener();
    Listener(const Listener&) = delete;
    Listener& operator=(const Listener&) = delete;

    /// Binds and starts accepting; throws core::ConfigError for a bad address, core::IoError
    /// if it cannot listen.
    void open();
    /// Stops accepting and closes every WebSocket session.
    void close();
    std::uint16_t port() const;
    bool serves_tls() const { return tls_ != nullptr; }
    ListenerCounters& counters() { return counters_; }
    const ListenerCounters& counters() const { return counters_; }

    // For the sessions (server_sessions.hpp).
    const ListenerOptions& options() const { return options_; }
    Router& router() { return router_; }
    /// Bytes queued on all connections: a session over the total closes.
    std::size_t& queued_bytes_total() { return queued_bytes_total_; }
    void track(SessionId id, std::weak_ptr<Session> s) { sessions_[id] = std::move(s); }
    void forget(SessionId id) { sessions_.erase(id); }

  private:
    void accept();

    ListenerOptions options_;
    ssl::context* tls_;
    Router& router_;
    tcp::acceptor acceptor_;
    asio::steady_timer accept_retry_;
    ListenerCounters counters_;
    std::size_t queued_bytes_total_ = 0;
    std::unordered_map<SessionId, std::weak_ptr<Session>> sessions_;  // WebSocket ones
};

}  // namespace packetgrid::net::detail
