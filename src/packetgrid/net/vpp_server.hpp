// SPDX-License-Identifier: MIT
#pragma once
// `packetgrid vpp-server`: the VPP as a live server (docs/protocol.md, docs/security.md).
//
// Devices connect over WebSocket at /ws/device and speak the protocol of protocol.hpp, each
// with its own credential; each VPP's DeviceHub decides their requests with the same
// pem::Coordinator as in-process. The grid side (the grid process, through the bridge)
// connects at /ws/grid with the grid credential: it gets each VPP's state every period and
// sends references. An operator reads the live state at GET /api/state (viewer role), sets a
// reference with POST /api/reference and adjusts the grid's controllers with
// POST /api/control (operator role, forwarded to the grid process). Over TLS all of it is
// https and wss. With a state file the registry, sequence marks, packet ledger, reference
// and counters survive a crash. One network thread runs every session and the hubs, so the
// hubs need no locks and a message is decided in the order it was read. Asio and Beast stay
// inside the net module's .cpp files.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/credentials.hpp"
#include "packetgrid/net/device_hub.hpp"
#include "packetgrid/net/nats_connection.hpp"

namespace packetgrid::net {

struct VppServerOptions {
    /// Address to bind; loopback unless told otherwise (docs/protocol.md, "Endpoints").
    std::string address = "127.0.0.1";
    /// TCP port; 0 picks a free one (see VppServer::port()).
    std::uint16_t port = 8750;
    /// One hub per VPP; a device's hello names its VPP (the first one by default).
    std::vector<DeviceHubOptions> vpps = {DeviceHubOptions{}};
    /// PEM certificate chain and private key: serve https and wss only. Both or neither.
    std::filesystem::path tls_cert, tls_key;
    /// Serve plaintext on an address that is not loopback. Refused without it: credentials
    /// would cross the network in the clear.
    bool allow_plaintext = false;
    /// The credential file (CredentialStore): devices and principals, reread when it
    /// changes (a revoked credential is refused at its next message). Empty: none.
    std::filesystem::path credential_file;
    /// Credentials given at start-up besides the file (principals from tokens passed in
    /// the environment; `open_devices` for loopback tests).
    Credentials credentials;
    /// SQLite file of the durable state (docs/security.md, "Durable state"); empty: none.
    std::filesystem::path state_file;
    /// Largest WebSocket message or HTTP body, bytes; a larger one closes the connection
    /// with WebSocket status 1009 and is counted.
    std::size_t max_message_bytes = 1 << 20;
    /// Items in one batch frame at most.
    std::size_t max_batch_items = 20000;
    /// Per-connection rate limit, messages (batch items) per second, with a burst of one
    /// second's worth; frames beyond it get a rate_limited error and are counted, unread.
    double max_messages_per_s = 200000.0;
    /// Open connections at most, HTTP and WebSocket alike; further ones are closed at accept.
    std::size_t max_connections = 20000;
    /// Reply bytes queued on one connection, and on all together, at most: a connection
    /// over its share stops being read until it drains; one that would take the total over
    /// is closed (a client that sends without reading cannot grow the server's memory).
    std::size_t max_queued_bytes = 4u << 20;
    std::size_t max_queued_bytes_total = 256u << 20;
    /// Every socket operation's timeout, seconds: the HTTP read, the TLS and WebSocket
    /// handshakes and the idle time after which a silent WebSocket is closed (heartbeats keep
    /// it open).
    double io_timeout_s = 30.0;
    /// Decision periods run on the server's clock at this speed (2: twice real time).
    double speed = 1.0;
    /// Checks an operator command (POST /api/control, JSON text) before it is forwarded to
    /// the grid process; false with `why` refuses it (400). Empty: forwarded unchecked.
    std::function<bool(const std::string& command, std::string* why)> check_command;
    /// The broker of a sharded VPP (docs/scale-out.md): used when a hub is a shard or an
    /// aggregator, whose start fails with a BrokerError naming the URL if no server answers.
    NatsOptions nats;
    /// A shard also takes devices through the broker: MQTT devices publish their frames on
    /// `pg/v1/<vpp>/dev/<shard>/<client>/up` and read the replies on `.../down`
    /// (mqtt_client.hpp), the same messages as over /ws/device.
    bool devices_over_broker = false;
    /// The dashboard (GET /, docs/dashboard.md) is embedded in the binary; a folder given
    /// here serves its own files instead (developing the page: edit, reload). Files it does
    /// not hold (the plotting library) stay the embedded ones.
    std::filesystem::path web_root;
    bool is_valid(core::Refusal* why = nullptr) const;
    /// Whether a hub is a shard or an aggregator (the server then needs the broker).
    bool sharded() const;
};

/// Server-wide counters (the hubs keep their own).
struct ServerCounters {
    std::int64_t connections_accepted = 0, connections_refused = 0, connections_open = 0;
    std::int64_t frames = 0, items = 0;
    std::int64_t oversize_closes = 0, rate_limited_frames = 0, timeouts = 0;
    std::int64_t http_requests = 0, http_errors = 0;
    /// Connections closed for speaking before a hello, for not reading their replies, for a
    /// revoked credential; TLS handshakes that failed; accept errors (out of descriptors);
    /// exceptions caught at a session's boundary.
    std::int64_t unauthenticated_closes = 0, slow_consumer_closes = 0, revoked_closes = 0;
    std::int64_t tls_failures = 0, accept_errors = 0, handler_exceptions = 0;
    /// Durable state: transactions written.
    std::int64_t state_commits = 0;
    /// Broker messages for no hub of this server (another VPP's subject); device links seen
    /// through the broker (MQTT clients).
    std::int64_t broker_unrouted = 0, broker_device_links = 0;
};

class VppServer {
  public:
    /// Throws core::ConfigError for invalid options (a plaintext bind off loopback without
    /// allow_plaintext, open devices off loopback), core::IoError for unreadable TLS or
    /// credential files. `warm` (optional, per VPP, may hold nulls) starts a hub's
    /// coordinator from a copy (DeviceHub::warm_start). With a state file the hubs are
    /// restored from it.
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
