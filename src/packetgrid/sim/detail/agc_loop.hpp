// SPDX-License-Identifier: MIT
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "packetgrid/control/agc.hpp"
#include "packetgrid/grid/dynamics.hpp"
#include "packetgrid/sim/detail/event_log.hpp"
#include "packetgrid/sim/detail/machine_setpoints.hpp"
#include "packetgrid/sim/detail/vpp_port.hpp"
#include "packetgrid/sim/scenario.hpp"

namespace packetgrid::sim::detail {

/// The AGC of every area (docs/grid.md, "AGC"): each cycle, an area's ACE through its
/// integrator, split over its participants by tier and participation factor, each within
/// what it can reach this cycle (control::AreaAgc). A machine's share moves its governor
/// reference (MachineSetpoints); a VPP's share is the engine's to route, to a VPP the AGC
/// drives (docs/architecture.md, "Who drives a VPP").
///
/// The area the MPC controls runs, while the MPC is active, as the residual AGC: on its
/// machines only (the engine sets it so), restarted from zero under each new plan.
class AgcLoop {
  public:
    /// Resolves every [[agc.area]] and participant against the grid and the VPPs; throws
    /// ConfigError at the key that names something that is not there.
    AgcLoop(const Scenario& sc, const grid::GridModel& g, const std::vector<VppPort>& vpps);

    bool empty() const { return areas_.empty(); }
    /// The frequency bias an area's AGC sets (0: none, the natural beta applies).
    double bias_mw_per_hz(int area) const;

    /// One AGC cycle at t_s; `ace_mw(area)` measures an area's ACE. Each VPP participant's
    /// share (generation-positive MW) goes to `vpp_share_mw[v]`, v its index in `vpps`.
    void cycle(double t_s,
               grid::GridModel& g,
               const std::vector<VppPort>& vpps,
               MachineSetpoints& setpoints,
               const std::function<double(int)>& ace_mw,
               std::vector<std::optional<double>>& vpp_share_mw,
               EventLog& log);
    /// Whether VPP number `vpp` takes part in an area's AGC.
    bool has_vpp_participant(int vpp) const;

    /// Runs `area` as the residual AGC (machines only) or as the scenario gives it, from a
    /// fresh integrator.
    void set_residual(int area, bool residual);
    /// Zeroes `area`'s integrator and shares (a new MPC plan).
    void restart(int area);
    /// An operator's new integral gain for the area named `name`; false if it has no AGC.
    bool set_gain(const std::string& name, double ki_per_s);

  private:
    struct Unit {
        int machine = -1;
        int vpp = -1;
        double share_mw = 0.0;
    };
    struct Area {
        int area = 0;  // index in the grid's area list
        std::string name;
        control::AreaAgcOptions options;  // as the scenario gives it
        std::vector<Unit> units;          // one per options.participants
        bool residual = false;
        std::vector<std::size_t> active;  // the participants in play
        std::unique_ptr<control::AreaAgc> agc;
        void rebuild(double period_s);
    };
    control::ParticipantState state_of(const Unit& u,
                                       const grid::GridModel& g,
                                       const std::vector<VppPort>& vpps,
                                       const MachineSetpoints& setpoints) const;

    double period_s_;
    std::vector<Area> areas_;
    std::vector<control::ParticipantState> states_;
    std::vector<double> shares_;
    std::vector<control::AgcLimitEvent> limit_events_;
};

}  // namespace packetgrid::sim::detail
