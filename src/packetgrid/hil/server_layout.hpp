// SPDX-License-Identifier: MIT
#pragma once
// Which of a scenario's VPPs a VPP server runs and how (docs/protocol.md, "packetgrid hil"):
// the server, the emulator and the grid process build their parts from the same scenario,
// so that a lockstep run decides every request as the in-process run does.

#include <cstddef>
#include <string>
#include <vector>

#include "packetgrid/net/hub_options.hpp"
#include "packetgrid/sim/scenario.hpp"

namespace packetgrid::hil {

/// The scenario's fleet VPPs as server hubs: the in-process VPP's coordinator, period,
/// packet length, seed and offer, decisions numbered as the in-process fleet numbers them.
/// Throws core::ConfigError if the scenario has no fleet VPP.
std::vector<net::HubOptions> hub_options(const sim::Scenario& sc);

/// The index of the scenario's fleet VPP named `name` ("" = the first); throws
/// core::ConfigError if there is none.
std::size_t fleet_vpp_index(const sim::Scenario& sc, const std::string& name);

}  // namespace packetgrid::hil
