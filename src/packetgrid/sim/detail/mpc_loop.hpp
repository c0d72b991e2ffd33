// SPDX-License-Identifier: MIT
#pragma once

#include <future>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "packetgrid/control/mpc.hpp"
#include "packetgrid/grid/dynamics.hpp"
#include "packetgrid/sim/detail/event_log.hpp"
#include "packetgrid/sim/detail/vpp_port.hpp"
#include "packetgrid/sim/operator_command.hpp"
#include "packetgrid/sim/scenario.hpp"

namespace packetgrid::sim::detail {

/// What a plan asks for at the instant it applies: its dispatched machines' targets and its
/// VPPs' references (for the engine to route), or neither when no plan has succeeded yet.
/// Either way the residual AGC restarts under it.
struct PlanStep {
    std::optional<std::vector<double>> gen_target_mw;        ///< per dispatched machine
    std::vector<std::pair<std::size_t, double>> vpp_ref_mw;  ///< (VPP index, MW)
};

/// The receding-horizon loop of the energy-aware MPC (docs/mpc.md, docs/design.md "Order of
/// operations"): at each sample it solves Eq. (1) on what is metered at that instant (never
/// on the event list), and its plan's first step becomes the dispatched machines' targets
/// and the VPPs' references; between samples droop and the residual AGC act. A failed
/// solve applies the previous plan shifted by one step. The loop changes nothing but its
/// own state: the engine hands it the machines and the area's AGC, and routes its plans.
class MpcLoop {
  public:
    /// Builds the controller for the scenario's [mpc] area: its machines (with their costs
    /// and the DC OPF schedule), its VPPs (those wholly inside it). `off_thread`: solve on a
    /// worker (real-time runs). Throws ConfigError at the key.
    MpcLoop(const Scenario& sc,
            const grid::GridModel& g,
            const std::vector<VppPort>& vpps,
            core::SimTime tick,
            bool off_thread);
    ~MpcLoop();

    /// The grid index of the area it controls, its dispatched machines (in its order) and
    /// the VPPs it dispatches (indices in the engine's list).
    int area() const;
    const std::vector<int>& machines() const;
    const std::vector<int>& vpps() const;

    /// After the grid's initialization: the schedule of a case without costs (its initial
    /// dispatch), which are the machines' first targets.
    const std::vector<double>& start(const grid::GridModel& g);
    /// The schedule P_G^r, one per dispatched machine: their targets under AGC.
    const std::vector<double>& schedule_mw() const;

    /// The sample at base step k: solves when it is time (or when asked to by an operator's
    /// command); in-process a plan applies now, off-thread (real time) at the first step
    /// after it is ready, and what it asks for is returned (nullopt: nothing applies now). A
    /// sample that finds the last solve running is skipped.
    std::optional<PlanStep> sample(std::int64_t k,
                                   double t_s,
                                   const grid::GridModel& g,
                                   const std::vector<VppPort>& vpps,
                                   EventLog& log);

    /// The operator's tuning ("" when applied, else why not).
    std::string tune(const OperatorCommand& c, const grid::GridModel& g);
    /// Hands its area to the AGC (false) or takes it back (true, with a plan made at once);
    /// whether that changed anything.
    bool set_active(bool active);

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
    std::optional<PlanStep> apply(control::MpcPlan plan, double t_s, EventLog& log);

    struct State;
    std::unique_ptr<State> s_;
};

}  // namespace packetgrid::sim::detail
