// SPDX-License-Identifier: MIT
#pragma once

#include <algorithm>
#include <vector>

#include "packetgrid/grid/dynamics.hpp"

namespace packetgrid::sim::detail {

/// Who moves each machine's governor reference. A machine the AGC dispatches alone gets its
/// initial dispatch plus its AGC share at once, every AGC cycle. A machine the MPC dispatches
/// follows a target (the plan's set-point, or its schedule under AGC) plus the residual AGC's
/// share, approached at its ramp rate every grid step.
class MachineSetpoints {
  public:
    explicit MachineSetpoints(int machines = 0)
        : slot_(static_cast<std::size_t>(machines), -1),
          agc_share_mw_(static_cast<std::size_t>(machines), 0.0) {}

    /// Hands `machine` to the MPC as its `slot`-th dispatched machine.
    void dispatch_by_mpc(int machine, int slot) { slot_[static_cast<std::size_t>(machine)] = slot; }
    bool by_mpc(int machine) const { return slot_[static_cast<std::size_t>(machine)] >= 0; }
    /// The MPC's set-points, one per dispatched machine, in the MPC's order.
    std::vector<double>& targets_mw() { return target_mw_; }

    /// Where the machine's AGC range is measured from: its target, or its initial dispatch.
    double base_mw(int machine, const grid::GridModel& g) const {
        const int s = slot_[static_cast<std::size_t>(machine)];
        return s >= 0 ? target_mw_[static_cast<std::size_t>(s)] : g.machine_p_initial_mw(machine);
    }
    /// An AGC share (generation-positive MW) for `machine`.
    void apply_agc_share(int machine, double share_mw, grid::GridModel& g) {
        if (by_mpc(machine))
            agc_share_mw_[static_cast<std::size_t>(machine)] = share_mw;
        else
            g.set_p_ref_mw(machine, g.machine_p_initial_mw(machine) + share_mw);
    }
    /// Drops the residual AGC's shares (a new plan, or a change of controller).
    void clear_agc_shares() { std::fill(agc_share_mw_.begin(), agc_share_mw_.end(), 0.0); }

    /// One grid step of the MPC's machines toward target + AGC share, at their ramp rates.
    void ramp(grid::GridModel& g, double dt_s) const {
        for (std::size_t m = 0; m < slot_.size(); ++m) {
            const int s = slot_[m];
            if (s < 0) continue;
            const int mi = static_cast<int>(m);
            const double ramp = g.machine_generator(mi).ramp_agc_mw_per_min / 60.0;
            const double want = target_mw_[static_cast<std::size_t>(s)] + agc_share_mw_[m];
            const double now = g.machine_p_ref_mw(mi);
            const double step = ramp > 0.0 ? ramp * dt_s : 1e9;
            g.set_p_ref_mw(mi, now + std::clamp(want - now, -step, step));
        }
    }

  private:
    std::vector<int> slot_;
    std::vector<double> agc_share_mw_;
    std::vector<double> target_mw_;
};

}  // namespace packetgrid::sim::detail
