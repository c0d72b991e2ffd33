// SPDX-License-Identifier: MIT
#pragma once
// `packetgrid vpp-server`: the VPP as a live server (docs/protocol.md).
//
// Devices connect over WebSocket at /ws/device and speak the protocol of protocol.hpp; each
// VPP's DeviceHub decides their requests with the same pem::Coordinator as in-process. The
// grid side (the grid process, through the bridge) connects at /ws/grid
// (grid_protocol.hpp): it gets each VPP's state every period and sends references. The
// operator reads the live state at GET /api/state, sets a reference with
// POST /api/reference and adjusts the grid's controllers with POST /api/control (forwarded
// to the grid process). One network thread runs every session and the hubs, so the hubs need
// no locks and a message is decided in the order it was read. Asio and Beast stay inside
// vpp_server.cpp and ws_client.cpp.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/device_hub.hpp"

namespace packetgrid::net {

struct VppServerOptions {
    /// Address to bind; loopback unless told otherwise (docs/protocol.md, "Endpoints").
    std::string address = "127.0.0.1";
    /// TCP port; 0 picks a free one (see VppServer::port()).
    std::uint16_t port = 8750;
    /// One hub per VPP; a device's hello names its VPP (the first one by default).
    std::vector<DeviceHubOptions> vpps = {DeviceHubOptions{}};
    /// Bearer token the operator API asks for on POST; empty: none.
    std::string operator_token;
    /// Largest WebSocket message or HTTP body, bytes; a larger one closes the connection
    /// with WebSocket status 1009 and is counted.
    std::size_t max_message_bytes = 1 << 20;
    /// Items in one batch frame at most.
    std::size_t max_batch_items = 20000;
    /// Per-connection rate limit, messages (batch items) per second, with a burst of one
    /// second's worth; frames beyond it get a rate_limited error and are counted, unread.
    double max_messages_per_s = 200000.0;
    /// Open connections at most; further ones are refused at accept.
    std::size_t max_connections = 20000;
    /// Every socket operation's timeout, seconds: the HTTP read, the WebSocket handshake
    /// and the idle time after which a silent WebSocket is closed (heartbeats keep it open).
    double io_timeout_s = 30.0;
    /// Decision periods run on the server's clock at this speed (2: twice real time).
    double speed = 1.0;
    /// Checks an operator command (POST /api/control, JSON text) before it is forwarded to
    /// the grid process; false with `why` refuses it (400). Empty: forwarded unchecked.
    std::function<bool(const std::string& command, std::string* why)> check_command;
    bool is_valid(core::Refusal* why = nullptr) const;
};

/// Server-wide counters (the hubs keep their own).
struct ServerCounters {
    std::int64_t connections_accepted = 0, connections_refused = 0, connections_open = 0;
    std::int64_t frames = 0, items = 0;
    std::int64_t oversize_closes = 0, rate_limited_frames = 0, timeouts = 0;
    std::int64_t http_requests = 0, http_errors = 0;
};

class VppServer {
  public:
    /// Throws core::ConfigError for invalid options. `warm` (optional, per VPP, may hold
    /// nulls) starts a hub's coordinator from a copy (DeviceHub::warm_start).
    explicit VppServer(const VppServerOptions& options,
                       const std::vector<const pem::Coordinator*>& warm = {});
    ~VppServer();  ///< stops the server
    VppServer(const VppServer&) = delete;
    VppServer& operator=(const VppServer&) = delete;

    /// Binds and starts the network thread; throws core::IoError if it cannot bind.
    void start();
    /// Closes every connection and joins the network thread. Idempotent.
    void stop();
    /// The bound port (after start()).
    std::uint16_t port() const;

    /// The JSON of GET /api/state, taken on the network thread (safe from any thread).
    std::string state_json();
    /// Sets a VPP's reference from any thread; false if the VPP is unknown.
    bool set_reference(const std::string& vpp, double p_ref_mw);

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace packetgrid::net
