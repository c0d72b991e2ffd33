// SPDX-License-Identifier: MIT
#pragma once

// What the engine's two grid models (GridDynamics on the DC network, phasor::AcGridDynamics
// on the AC one) keep alike about a case, apart from their physics: its control areas and
// the tie lines between them with their schedules, the machines' generators and areas, the
// named injections (VPPs) with their shapes over buses and their values, and how a load
// step is shared among buses. Each model holds one and keeps only its own equations.

#include <Eigen/Dense>
#include <utility>
#include <vector>

#include "packetgrid/grid/case.hpp"
#include "packetgrid/grid/machine_spec.hpp"

namespace packetgrid::grid {

/// A tie line of an area: a branch to another area, `sign` +1 when its from end is in the
/// area (its from-end flow then leaves the area), -1 when its to end is.
struct TieLine {
    int branch = 0;  ///< row in Case::branches
    double sign = 1.0;
};

class GridBookkeeping {
  public:
    /// The areas of `c`'s buses and the machines'. Throws core::ConfigError for a machine
    /// that names no generator of `c` or whose parameters break a rule, and for an in-service
    /// generator that is neither renewable nor a machine.
    GridBookkeeping(const Case& c, const std::vector<MachineSpec>& machines);

    /// Areas in ascending number; `area` arguments index this list.
    const std::vector<int>& area_numbers() const { return area_numbers_; }
    /// The index of area `number`, -1 if no bus is in it.
    int area_index(int number) const;
    int bus_area(int bus_row) const { return bus_area_[static_cast<std::size_t>(bus_row)]; }
    int machine_area(int machine) const { return machine_area_[static_cast<std::size_t>(machine)]; }
    /// The load of an area's buses in `c` now, MW.
    double area_load_mw(const Case& c, int area) const;
    const std::vector<TieLine>& ties(int area) const {
        return ties_[static_cast<std::size_t>(area)];
    }
    /// An area's scheduled net export, MW (the models set it to the initial tie flow).
    double tie_schedule_mw(int area) const {
        return tie_schedule_mw_[static_cast<std::size_t>(area)];
    }
    void set_tie_schedule_mw(int area, double p_mw) {
        tie_schedule_mw_[static_cast<std::size_t>(area)] = p_mw;
    }

    /// The generator of `c` a machine stands for.
    const Generator& machine_generator(const Case& c, int machine) const {
        return c
            .generators[static_cast<std::size_t>(generator_of_[static_cast<std::size_t>(machine)])];
    }

    /// A named injection spread evenly over `bus_numbers` of `c`; returns its handle.
    /// Throws core::ConfigError for no bus or a bus not in `c`.
    int add_injection(const Case& c, const std::vector<int>& bus_numbers);
    /// Sets an injection's value, MW (generation-positive); whether it changed.
    bool set_injection_mw(int handle, double p_mw);
    /// Every injection's value spread over its buses and summed per bus, MW: each bus's
    /// share times the value, added injection by injection (the AC model's view).
    std::vector<double> injection_per_bus_mw() const;
    /// Adds to `p` (per bus, system pu) each injection's shape times its value over
    /// `base_mva`, as whole vectors (the DC model's view).
    void add_injections_pu(Eigen::VectorXd& p, double base_mva) const;
    /// Takes the injections' values off the buses' loads of `c` (a power flow that holds
    /// them), injection by injection.
    void take_injections_from_loads(Case& c) const;

  private:
    std::vector<int> area_numbers_, bus_area_, machine_area_;
    std::vector<int> generator_of_;  ///< per machine, row in Case::generators
    std::vector<std::vector<TieLine>> ties_;
    std::vector<double> tie_schedule_mw_;
    // Per injection: its buses with their shares, the same as a dense vector over the buses,
    // and its value.
    std::vector<std::vector<std::pair<int, double>>> injection_shares_;
    std::vector<Eigen::VectorXd> injection_shape_;
    std::vector<double> injection_mw_;
    std::size_t bus_count_ = 0;
};

/// Spreads a load step of `delta_mw` over `bus_rows` in proportion to their loads (evenly
/// when they have none), adds each part to its bus's Pd in `c` and returns the parts, MW, in
/// the order of `bus_rows`.
std::vector<double> share_load_step(Case& c, const std::vector<int>& bus_rows, double delta_mw);

}  // namespace packetgrid::grid
