// SPDX-License-Identifier: MIT
#pragma once
// Ports on the loopback interface, for a supervisor that starts servers as child processes
// (`packetgrid hil`): one for a child to listen on, and whether a child listens yet.

#include <cstdint>

namespace packetgrid::net {

/// A loopback port that no socket is bound to now: bound and released, so another process
/// may take it before the child does (a small race, acceptable on loopback). Throws
/// core::IoError if no port can be bound.
std::uint16_t free_loopback_port();

/// Whether something accepts TCP connections on 127.0.0.1:`port` now.
bool loopback_port_accepts(std::uint16_t port);

}  // namespace packetgrid::net
