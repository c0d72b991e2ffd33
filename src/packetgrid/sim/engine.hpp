// SPDX-License-Identifier: MIT
#pragma once

#include <atomic>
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
    /// Called at the start of every base step (real-time pacing).
    std::function<void(std::int64_t step, double t_s)> before_grid_step;
    /// An operator's command as received (its JSON text) and parsed.
    struct ReceivedCommand {
        std::string text;
        OperatorCommand command;
    };
    /// Polled at the start of every base step: operator commands to apply now (recorded in
    /// the event log with whether they were applied).
    std::function<std::vector<ReceivedCommand>()> poll_commands;
    /// Solve the MPC on a worker thread and apply each plan at the first grid step after it
    /// is ready (real-time runs: the grid loop never waits for a solve). Off: the plan
    /// applies at its sample instant, deterministically.
    bool mpc_off_thread = false;
    /// A live view of the run for the operator's dashboard, called on the engine's thread
    /// every `live_period_s` of simulated time (the HIL grid process sends it to the VPP
    /// server). The sample holds t_s, the active controller, the centre-of-inertia and area
    /// frequencies, each area's ACE and tie flow, each machine's electrical power, each
    /// VPP's report and reference, the MPC's latest plan and the event log's entries since
    /// the last sample (docs/dashboard.md, "The live stream"). Outputs do not depend on it.
    std::function<void(nlohmann::ordered_json sample)> on_live_sample;
    double live_period_s = 0.1;
    /// Adds sections to summary.json before it is written (the HIL figures).
    std::function<void(nlohmann::ordered_json& summary)> finish_summary;
    /// Set (by a signal handler, say) to end the run early: run_scenario throws
    /// core::Interrupted at the next base step, so the staged outputs are removed.
    const std::atomic<bool>* stop = nullptr;
};

struct RunResult {
    nlohmann::ordered_json summary;
    std::filesystem::path timeseries;  ///< staged (not yet committed) timeseries.csv
};

/// A scenario's run, one base step at a time (a grid step, or a device step when there is no
/// grid). Each step runs its phases in the order docs/design.md ("Order of operations")
/// gives, one method each:
///
///   operator commands -> MPC sample -> events -> AGC cycle -> VPP periods -> plant -> record
///
/// At a VPP period's start the VPP takes its reference (from the AGC, the MPC or its own
/// signal), its coordinator decides the requests pending from the end of the last period
/// against P_base + P_ref, the granted packets start and the fleet steps over the period.
/// A timeseries row at t_s reports the step that ends at t_s.
class Engine {
  public:
    /// Builds every part of the run and checks every reference between the parts (the
    /// machines, areas and buses the scenario names, AGC participants, event targets, the
    /// MPC's area and costs) before anything runs: a scenario that names what is not there
    /// throws core::ConfigError at the key, with its file:line:col.
    Engine(const Scenario& scenario, const RunOptions& options);
    ~Engine();
    Engine(const Engine&) = delete;
    Engine& operator=(const Engine&) = delete;

    /// Burns the VPPs in, brings the grid to its steady state at t = 0 and stages
    /// timeseries.csv in `out`.
    void start(OutputDir& out);
    /// True once the scenario's duration has been run.
    bool done() const;
    /// One base step.
    void step();
    /// Closes timeseries.csv and stages summary.json and scenario.resolved.toml in `out`.
    RunResult finish(OutputDir& out);

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// Runs a scenario and stages timeseries.csv, summary.json and scenario.resolved.toml in
/// `out` (the caller adds figures and commits).
RunResult run_scenario(const Scenario& scenario, OutputDir& out, const RunOptions& options);

/// The seed of the scenario's VPP number `index`: each VPP's random streams get their own,
/// so adding a VPP does not change another's (the emulator builds the same fleet with it).
std::uint64_t vpp_seed(std::uint64_t seed, std::size_t index);

}  // namespace packetgrid::sim
