// SPDX-License-Identifier: MIT
#pragma once
// The networked layout's subcommands: vpp-server and emulate.

#include <CLI/CLI.hpp>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "packetgrid/sim/engine.hpp"

struct NetArgs {
    CLI::App* server_cmd = nullptr;
    CLI::App* emulate_cmd = nullptr;
    std::string scenario, vpp;
    std::string address = "127.0.0.1";
    std::uint16_t port = 8750;
    std::string device_token, operator_token;
    double speed = 1.0;
    double duration_s = 0.0;
    int connections = 1;
    std::int64_t steps = 0;
    std::vector<std::string> overrides;
    bool quiet = false;
    bool lockstep = false;
    double max_rate = 200000.0;
};

/// `packetgrid run` as the grid process of the HIL layout.
struct GridSideArgs {
    std::string vpp_server;  ///< host:port of /ws/grid (the server, or the bridge); "" = none
    std::string operator_token;
    double speed = 0.0;  ///< pace the grid at this multiple of real time; 0 = as fast as it goes
};
void add_grid_side_options(CLI::App& run, GridSideArgs& args);

/// Wires RunOptions for the grid process: RemoteVpp for the fleet VPPs over one GridLink,
/// pacing, and the realtime section of summary.json. Keeps the link alive for the run.
class GridSide {
  public:
    GridSide(const GridSideArgs& args,
             const packetgrid::sim::Scenario& scenario,
             packetgrid::sim::RunOptions& options);
    ~GridSide();

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

void add_net_commands(CLI::App& app, NetArgs& args);

struct HilArgs {
    CLI::App* hil_cmd = nullptr;
    CLI::App* bridge_cmd = nullptr;
    std::string scenario, out;
    bool lockstep = false, quiet = false;
    double speed = 1.0;
    int connections = 2;
    double latency_ms = 0.0, quantum_mw = 0.0;
    std::uint16_t listen_port = 8751, bridge_server_port = 8750;
    std::uint16_t server_port = 0;  ///< hil: 0 picks a free one
    std::string operator_token;
    std::vector<std::string> overrides;
};
void add_hil_commands(CLI::App& app, HilArgs& args);
int run_hil(const HilArgs& args);
int run_bridge_command(const HilArgs& args);
int run_vpp_server(const NetArgs& args);
int run_emulate(const NetArgs& args);
