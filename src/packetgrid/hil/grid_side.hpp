// SPDX-License-Identifier: MIT
#pragma once
// The grid process's end of the HIL layout (docs/protocol.md, "packetgrid hil"): the
// engine's fleet VPPs run by a VPP server over the network, operator commands from it, the
// engine's live samples to it, and real-time pacing.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "packetgrid/sim/engine.hpp"
#include "packetgrid/sim/scenario.hpp"

namespace packetgrid::hil {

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

}  // namespace packetgrid::hil
