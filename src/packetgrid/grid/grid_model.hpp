// SPDX-License-Identifier: MIT
#pragma once

// What the engine's controllers see of a transmission grid, whichever model runs it: the DC
// network with classical machines (grid::GridDynamics) or the AC phasor-domain network with
// GENROU machines, exciters and governors (phasor::AcGridDynamics). Units: MW, Hz, s;
// generation-positive for machines and injections.

#include <Eigen/Dense>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "packetgrid/grid/case.hpp"

namespace packetgrid::grid {

struct GridOptions;

class GridModel {
  public:
    virtual ~GridModel() = default;

    /// A named injection (a VPP) spread evenly over `bus_numbers`; returns its handle.
    /// Call before initialize().
    virtual int add_injection(const std::vector<int>& bus_numbers) = 0;
    virtual void set_injection_mw(int handle, double p_mw) = 0;
    /// Steady state at t = 0 with the case's dispatch and the injections' current values.
    virtual void initialize() = 0;
    /// One step of options().step_s with the inputs held over it.
    virtual void step() = 0;

    // Inputs.
    virtual void set_p_ref_mw(int machine, double p_mw) = 0;  ///< governor reference
    /// Adds `delta_mw` of load at `bus_rows`, in proportion to their load (evenly if none).
    virtual void step_load(const std::vector<int>& bus_rows, double delta_mw) = 0;
    virtual void trip_machine(int machine) = 0;
    virtual void trip_branch(int branch_row) = 0;

    // Outputs.
    virtual double time_s() const = 0;
    virtual double f_coi_hz() const = 0;
    virtual double area_f_hz(int area) const = 0;
    /// Net export of an area over its tie lines, MW.
    virtual double p_tie_mw(int area) const = 0;
    virtual double p_tie_scheduled_mw(int area) const = 0;
    virtual double machine_pe_mw(int machine) const = 0;
    virtual double machine_pm_mw(int machine) const = 0;
    virtual double machine_p_ref_mw(int machine) const = 0;
    virtual double machine_p_initial_mw(int machine) const = 0;
    virtual bool machine_in_service(int machine) const = 0;
    virtual double load_mw() const = 0;
    virtual double renewables_mw() const = 0;
    /// Net injection per bus (MW, generation-positive, case order) of loads, shunts and
    /// renewables, load steps included: what meters of the loads and renewables report.
    /// Machines and VPP injections are not in it.
    virtual Eigen::VectorXd metered_injection_mw() const = 0;
    /// Branch flows (MW, case order, from end).
    virtual std::vector<double> branch_flows_mw() const = 0;
    /// The lowest and highest bus voltage magnitude (pu) now; none for a model without
    /// voltages (DC).
    virtual std::optional<std::pair<double, double>> voltage_range_pu() const = 0;

    virtual int machines() const = 0;
    virtual int machine_area(int machine) const = 0;
    virtual const std::string& machine_name(int machine) const = 0;
    /// The case generator a machine stands for (limits, ramp, cost).
    virtual const Generator& machine_generator(int machine) const = 0;
    /// Areas in ascending number; `area` arguments index this list.
    virtual const std::vector<int>& area_numbers() const = 0;
    virtual int area_index(int number) const = 0;
    /// Frequency bias beta = (sum S_i (1/R_i + D_i) + D_L P_L) / f0 of an area, MW/Hz.
    virtual double natural_bias_mw_per_hz(int area) const = 0;
    virtual const Case& grid_case() const = 0;
    virtual const GridOptions& options() const = 0;
};

}  // namespace packetgrid::grid
