// SPDX-License-Identifier: MIT
#pragma once
// The networked layout of a scenario (docs/protocol.md, "packetgrid hil"): which of its VPPs
// the VPP server runs and how, and the grid process's end. The server, the emulator and the
// grid process build their parts from the same scenario here, so that a lockstep run
// decides every request as the in-process run does.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "packetgrid/net/device_hub.hpp"
#include "packetgrid/pem/fleet.hpp"
#include "packetgrid/sim/engine.hpp"
#include "packetgrid/sim/scenario.hpp"

namespace packetgrid::net {

/// Lockstep: the devices report the last two steps of their burn-in before the run starts
/// (the server's first report needs the baseline of the step before it), so the hub's step 0
/// is the burn-in's next-to-last step.
inline std::int64_t lockstep_first_step(const pem::FleetOptions& fleet) {
    return fleet.burn_in_steps() - 1;
}

/// The scenario's fleet VPPs as server hubs: the in-process VPP's coordinator, period,
/// packet length, seed and offer, decisions numbered as the in-process fleet numbers them.
/// Throws core::ConfigError if the scenario has no fleet VPP.
std::vector<DeviceHubOptions> hub_options(const sim::Scenario& sc, bool lockstep);

/// The index of the scenario's fleet VPP named `name` ("" = the first); throws
/// core::ConfigError if there is none.
std::size_t fleet_vpp_index(const sim::Scenario& sc, const std::string& name);

/// The grid process of the HIL layout (`packetgrid run --vpp-server`).
struct GridSideOptions {
    /// [ws://|wss://]host:port of /ws/grid (the server, or the bridge in front of it);
    /// "" = in-process VPPs.
    std::string vpp_server;
    /// wss: the CA the server's certificate chains to (empty: the system's).
    std::filesystem::path ca_file;
    /// The grid credential (never on a command line: from the environment, docs/security.md).
    std::string grid_token;
    /// Pace the grid at this multiple of real time; 0 = unpaced.
    double speed = 0.0;
};

/// Wires RunOptions for the grid process: every fleet VPP a RemoteVpp over one GridLink,
/// operator commands from the link, pacing and the realtime section of summary.json. Keeps
/// the link alive for the run. Throws core::ConfigError for bad options or a server that
/// does not run the scenario's fleet VPPs, core::IoError if it cannot be reached.
class GridSide {
  public:
    GridSide(const GridSideOptions& options, const sim::Scenario& sc, sim::RunOptions& run);
    ~GridSide();

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace packetgrid::net
