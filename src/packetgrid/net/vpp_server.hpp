// SPDX-License-Identifier: MIT
#pragma once
// `packetgrid vpp-server`: the VPP as a live server (docs/protocol.md, docs/security.md).
//
// Devices connect over WebSocket at /ws/device and speak the protocol of protocol.hpp, each
// with its own credential; each VPP's hub (hub.hpp) decides their requests with the same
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
#include "packetgrid/net/hub_options.hpp"
#include "packetgrid/net/nats_connection.hpp"
#include "packetgrid/pem/coordinator.hpp"

namespace packetgrid::net {

struct VppServerOptions {
    /// Address to bind; loopback unless told otherwise (docs/protocol.md, "Endpoints").
    std::string address = "127.0.0.1";
    /// TCP port; 0 picks a free one (see VppServer::port()).
    std::uint16_t port = 8750;
    /// One hub per VPP; a device's hello names its VPP (the first one by default).
    std::vector<HubOptions> vpps = {HubOptions{}};
    /// The part of its VPPs this server plays (docs/scale-out.md): all of each (whole), one
    /// shard of them, or the aggregator of the shards.
    HubRole role = HubRole::kWhole;
    /// A whole VPP decides in lockstep with the grid (packetgrid hil --lockstep) instead of
    /// online on the server's clock; a shard and an aggregator always do.
    bool lockstep = false;
    /// A shard's place (shard of shards); an aggregator's shard count (shards).
    int shard = 0, shards = 1;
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
    /// The broker of a sharded VPP (docs/scale-out.md): used by a shard or an aggregator,
    /// whose start fails with a BrokerError naming the URL if no server answers.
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
    /// Whether this server is a shard or an aggregator (it then needs the broker).
    bool sharded() const { return role != HubRole::kWhole; }
    /// Whether its hubs decide in lockstep.
    bool decides_in_lockstep() const { return lockstep || sharded(); }
};

class VppServer {
  public:
    /// Throws core::ConfigError for invalid options (a plaintext bind off loopback without
    /// allow_plaintext, open devices off loopback), core::IoError for unreadable TLS or
    /// credential files. `warm` (optional, per VPP, may hold nulls) starts a lockstep hub's
    /// or an aggregator's coordinator from a copy (LockstepHub::warm_start). With a state
    /// file the hubs are restored from it.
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
    /// Why the server stopped itself, once it has: its state could not be written, or its
    /// state file was deleted or replaced under it (docs/security.md, "Durable state"), or a
    /// shard or an aggregator lost its broker. Empty while it serves. A process that runs the
    /// server exits non-zero then, so that whoever supervises it sees a failure (safe from any
    /// thread).
    std::string failure() const;

    /// The JSON of GET /api/state, taken on the network thread (safe from any thread).
    std::string state_json();
    /// Sets a VPP's reference from any thread (an online VPP's; docs/protocol.md,
    /// "Endpoints"); false if the server runs no such VPP online.
    bool set_reference(const std::string& vpp, double p_ref_mw);

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace packetgrid::net
