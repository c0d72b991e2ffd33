// SPDX-License-Identifier: MIT
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>

#include "packetgrid/pem/vpp.hpp"
#include "packetgrid/sim/operator_command.hpp"
#include "packetgrid/sim/output_dir.hpp"
#include "packetgrid/sim/scenario.hpp"

namespace packetgrid::sim {

struct RunOptions {
    /// Worker threads including the caller; 0 = hardware concurrency. Results do not depend
    /// on it.
    unsigned threads = 0;
    /// Progress lines on stderr (about every 10 % of simulated time).
    bool progress = true;
    /// Makes the scenario's fleet VPP number `index` (the scenario's VPP list) instead of the
    /// in-process pem::FleetVpp: the HIL grid process puts net::RemoteVpp here.
    std::function<std::unique_ptr<pem::Vpp>(std::size_t index, const VppSpec& spec)> make_fleet_vpp;
    /// Called at the start of every grid step (real-time pacing).
    std::function<void(std::int64_t step, double t_s)> before_grid_step;
    /// An operator's command as received (its JSON text) and parsed.
    struct ReceivedCommand {
        std::string text;
        OperatorCommand command;
    };
    /// Polled at the start of every grid step: operator commands to apply now (recorded in
    /// the event log with whether they were applied).
    std::function<std::vector<ReceivedCommand>()> poll_commands;
    /// Solve the MPC on a worker thread and apply each plan at the first grid step after it
    /// is ready (real-time runs: the grid loop never waits for a solve). Off: the plan
    /// applies at its sample instant, deterministically.
    bool mpc_off_thread = false;
    /// Adds sections to summary.json before it is written (the HIL figures).
    std::function<void(nlohmann::ordered_json& summary)> finish_summary;
};

struct RunResult {
    nlohmann::ordered_json summary;
    std::filesystem::path timeseries;  ///< staged (not yet committed) timeseries.csv
};

/// Runs a scenario and stages timeseries.csv, summary.json and scenario.resolved.toml in
/// `out` (the caller adds figures and commits).
///
/// Order at one instant (DESIGN.md section 3, written down here once): each VPP takes its
/// reference for the coming period, its coordinator decides on the requests pending from the
/// end of the last period against P_base + P_ref, the granted packets start, and then the
/// plant (the fleet) is stepped over the period. A timeseries row at t_s reports the period
/// that ends at t_s: mean power over it, the reference it was asked for, state at t_s.
RunResult run_scenario(const Scenario& scenario, OutputDir& out, const RunOptions& options);

/// The seed of the scenario's VPP number `index`: each VPP's random streams get their own,
/// so adding a VPP does not change another's (the emulator builds the same fleet with it).
std::uint64_t vpp_seed(std::uint64_t seed, std::size_t index);

}  // namespace packetgrid::sim
