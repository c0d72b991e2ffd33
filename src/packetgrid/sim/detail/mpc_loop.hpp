// SPDX-License-Identifier: MIT
#pragma once

#include <future>
#include <memory>
#include <string>
#include <vector>

#include "packetgrid/control/mpc.hpp"
#include "packetgrid/grid/dynamics.hpp"
#include "packetgrid/sim/detail/agc_loop.hpp"
#include "packetgrid/sim/detail/event_log.hpp"
#include "packetgrid/sim/detail/machine_setpoints.hpp"
#include "packetgrid/sim/detail/vpp_port.hpp"
#include "packetgrid/sim/operator_command.hpp"
#include "packetgrid/sim/scenario.hpp"

namespace packetgrid::sim::detail {

/// Everything a plan touches: the VPPs it gives references, the machines it gives targets
/// and the residual AGC it restarts.
struct PlanTargets {
    std::vector<VppPort>& vpps;
    MachineSetpoints& setpoints;
    AgcLoop& agc;
};

/// The receding-horizon loop of the energy-aware MPC (docs/mpc.md, docs/design.md "Order of
/// operations"): at each sample it solves Eq. (1) on what is metered at that instant (never
/// on the event list), and its plan's first step becomes the dispatched machines' targets
/// and the VPPs' references; between samples droop and the residual AGC act. A failed
/// solve applies the previous plan shifted by one step.
class MpcLoop {
  public:
    /// Builds the controller for the scenario's [mpc] area: its machines (with their costs
    /// and the DC OPF schedule), its VPPs (those wholly inside it). Hands the machines to
    /// `setpoints` and the area's AGC to residual mode. `off_thread`: solve on a worker
    /// (real-time runs). Throws ConfigError at the key.
    MpcLoop(const Scenario& sc,
            const grid::GridModel& g,
            const std::vector<VppPort>& vpps,
            core::SimTime tick,
            bool off_thread,
            MachineSetpoints& setpoints,
            AgcLoop& agc);
    ~MpcLoop();

    /// After the grid's initialization: the schedule of a case without costs (its initial
    /// dispatch), and the first targets.
    void start(const grid::GridModel& g, MachineSetpoints& setpoints);

    /// The sample at base step k: solves when it is time (or when asked to by an operator's
    /// command); in-process the plan applies now, off-thread (real time) it applies at the
    /// first step after it is ready. A sample that finds the last solve running is skipped.
    void sample(
        std::int64_t k, double t_s, const grid::GridModel& g, PlanTargets targets, EventLog& log);

    /// The operator's commands for the MPC ("" when applied, else why not).
    std::string tune(const OperatorCommand& c, const grid::GridModel& g);
    std::string switch_to(Controller c, PlanTargets targets);

    /// The "mpc" section of summary.json, without its wall-clock keys.
    void write_summary(nlohmann::ordered_json& mpc, const grid::GridModel& g) const;
    /// Its wall-clock keys (solve times).
    void write_wall_clock(nlohmann::ordered_json& mpc) const;

    /// Whether the MPC controls its area now (an operator may hand it back to the AGC).
    bool active() const;
    /// The live view's "mpc" part: whether it is active and, for each VPP it dispatches,
    /// its latest plan over the horizon from the instant it was applied (the dashboard
    /// draws it ahead of now).
    nlohmann::ordered_json live_plan() const;

  private:
    control::MpcInput input(const grid::GridModel& g, const std::vector<VppPort>& vpps) const;
    void apply(control::MpcPlan plan, double t_s, PlanTargets targets, EventLog& log);

    struct State;
    std::unique_ptr<State> s_;
};

}  // namespace packetgrid::sim::detail
