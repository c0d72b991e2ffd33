// SPDX-License-Identifier: MIT
#pragma once
// `packetgrid bridge`: the paper's microcontroller between the VPP server and the real-time
// grid simulator. It accepts the grid process's /ws/grid connection, opens its own to the
// server (over TLS for wss), and relays the two directions (VPP states down, references up),
// optionally quantizing the values it carries and delaying every message (docs/protocol.md,
// "The grid side"). When the server goes away (a crash, a restart) it keeps the grid's side
// open, reconnects with backoff, says the grid's hello again and carries on.

#include <atomic>
#include <cstdint>
#include <string>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/endpoint.hpp"

namespace packetgrid::net {

struct BridgeOptions {
    std::string listen_address = "127.0.0.1";
    /// Port the grid process connects to; 0 picks a free one.
    std::uint16_t listen_port = 8751;
    /// The VPP server's address (ws:// or wss:// with its CA).
    Endpoint server;
    /// Added one-way latency per message, ms (each direction); order is kept.
    double latency_ms = 0.0;
    /// Quantum of the MW and MWh values carried (a fixed-point link, like a
    /// microcontroller's ADC/DAC), 0 for none: each is rounded to a multiple of it.
    double quantum_mw = 0.0;
    /// Connect and handshake timeout, seconds.
    double timeout_s = 10.0;
    bool is_valid(core::Refusal* why = nullptr) const;
};

struct BridgeCounters {
    std::int64_t connections = 0, to_grid = 0, to_server = 0, failures = 0;
    std::int64_t reconnects = 0;  ///< connections to the server opened again
};

/// Rounds the values of one grid-protocol message to the quantum (returns it unchanged if
/// quantum_mw is 0 or it is not a message with such values).
std::string quantize_grid_message(const std::string& text, double quantum_mw);

/// Serves until `stop` is set (checked every 50 ms). `on_listening` gets the bound port.
/// Throws core::IoError if it cannot listen.
BridgeCounters run_bridge(const BridgeOptions& options,
                          const std::atomic<bool>& stop,
                          void (*on_listening)(std::uint16_t port) = nullptr);

}  // namespace packetgrid::net
