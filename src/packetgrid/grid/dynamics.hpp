// SPDX-License-Identifier: MIT
#pragma once

// Frequency dynamics of a transmission case: classical machines (swing equation behind x'd)
// with TGOV1 governors on the DC network, loads with frequency sensitivity, renewables as
// flat injections, and named injections (VPPs). docs/grid.md, "Equations", has them.
//
// Units: inputs and outputs in MW, Hz, s (generation-positive for machines and injections);
// machine parameters on the machine base; the network in per unit on the system base.
//
// The network is linear in the machines' internal angles and the bus injections, so with
// K = B_bus + Y_g factored once per topology, every quantity the dynamics need (machine
// electrical powers, area interchanges) is  G delta + z_inputs - D_L dw_coi z_load  with
// small dense G and z vectors precomputed from K. A step is then a few dozen flops per
// machine, independent of the number of buses; bus angles are solved only when asked for.

#include <Eigen/Dense>
#include <Eigen/SparseLU>
#include <memory>
#include <string>
#include <vector>

#include "packetgrid/core/fields.hpp"
#include "packetgrid/core/sim_time.hpp"
#include "packetgrid/grid/case.hpp"
#include "packetgrid/grid/grid_bookkeeping.hpp"
#include "packetgrid/grid/grid_model.hpp"
#include "packetgrid/grid/machine_spec.hpp"
#include "packetgrid/grid/power_flow.hpp"

namespace packetgrid::grid {

struct GridOptions {
    /// Integration step, s (RK4). 5-20 ms give the same nadir here (docs/grid.md, "Parameters").
    double step_s = 0.01;
    double frequency_hz = 60.0;
    /// Load frequency sensitivity D_L, % load per % frequency (Kundur: 1-2).
    double load_damping = 1.0;

    template <class V>
    void visit(V& v) {
        v("step_s", step_s, {"s", "integration step (RK4), whole microseconds"});
        v("frequency_hz", frequency_hz, {"Hz", "nominal frequency"});
        v("load_damping", load_damping, {"", "load frequency sensitivity D_L, % per %"});
        v.rule("step_s", step_s, step_s > 0.0 && step_s <= 0.1 && core::is_whole_us(step_s),
               "0 < step_s <= 0.1, whole microseconds");
        PG_RULE(v, frequency_hz, frequency_hz == 50.0 || frequency_hz == 60.0);
        PG_RULE(v, load_damping, load_damping >= 0.0 && load_damping <= 10.0);
    }
    bool is_valid(core::Refusal* why = nullptr) const { return core::check_rules(*this, why); }
};

class GridDynamics final : public GridModel {
  public:
    /// Every in-service generator that is not renewable must appear in `machines`;
    /// renewables become flat injections at their case output.
    GridDynamics(Case c, std::vector<MachineSpec> machines, const GridOptions& options);

    /// A named injection (a VPP) spread evenly over `bus_numbers`; returns its handle.
    /// Call before initialize().
    int add_injection(const std::vector<int>& bus_numbers) override;
    void set_injection_mw(int handle, double p_mw) override;

    /// Steady state at t = 0 (docs/design.md, "Burn-in"): a DC power flow with the case's dispatch,
    /// the current injections, and the REF machine taking the residual; machine angles and
    /// governors consistent with it; interchange schedules equal to the initial flows.
    void initialize() override;

    /// One RK4 step of step_s with inputs held over it.
    void step() override;

    // Inputs.
    void set_p_ref_mw(int machine, double p_mw) override;  ///< governor reference
    /// Adds `delta_mw` of load at `bus_rows`, in proportion to their load (evenly if none).
    void step_load(const std::vector<int>& bus_rows, double delta_mw) override;
    void trip_machine(int machine) override;
    void trip_branch(int branch_row) override;

    // Outputs.
    double time_s() const override { return t_s_; }
    double f_coi_hz() const override;
    double area_f_hz(int area) const override;
    /// Net export of an area over its tie lines, MW.
    double p_tie_mw(int area) const override;
    double p_tie_scheduled_mw(int area) const override { return book_.tie_schedule_mw(area); }
    double machine_pe_mw(int machine) const override;
    double machine_pm_mw(int machine) const override;
    double machine_p_ref_mw(int machine) const override { return p_ref_mw_[machine]; }
    double machine_p_initial_mw(int machine) const override { return p_initial_mw_[machine]; }
    bool machine_in_service(int machine) const override { return in_service_[machine]; }
    double load_mw() const override;
    double renewables_mw() const override { return renewables_mw_; }
    /// Net injection per bus (MW, generation-positive, case order) of loads, shunts and
    /// renewables at nominal frequency, load steps included: what meters of the loads and
    /// renewables report. Machines and VPP injections are not in it.
    Eigen::VectorXd metered_injection_mw() const override { return p_fixed_ * case_.base_mva; }
    /// Branch flows (MW, case order) from a full network solve.
    std::vector<double> branch_flows_mw() const override;
    std::optional<std::pair<double, double>> voltage_range_pu() const override {
        return std::nullopt;
    }

    int machines() const override { return static_cast<int>(specs_.size()); }
    int machine_area(int machine) const override { return book_.machine_area(machine); }
    const std::string& machine_name(int machine) const override;
    /// The case generator a machine stands for (limits, ramp, cost).
    const Generator& machine_generator(int machine) const override;
    /// Areas in ascending number; `area` arguments index this list.
    const std::vector<int>& area_numbers() const override { return book_.area_numbers(); }
    int area_index(int number) const override { return book_.area_index(number); }
    /// Frequency bias beta = (sum S_i (1/R_i + D_i) + D_L P_L) / f0 of an area, MW/Hz.
    double natural_bias_mw_per_hz(int area) const override;
    const Case& grid_case() const override { return case_; }
    const GridOptions& options() const override { return options_; }

  private:
    void build_network();
    void refresh_inputs();
    Eigen::VectorXd bus_injections_pu() const;
    void derivative(const Eigen::VectorXd& x, Eigen::VectorXd& dx) const;
    double coi_dw(const Eigen::VectorXd& x) const;
    /// Row `row` of the observables (P_e of machine `row`, or interchange of area
    /// row - machines), per unit.
    double observable_pu(Eigen::Index row) const;

    Case case_;
    std::vector<MachineSpec> specs_;
    GridOptions options_;
    GridBookkeeping book_;  ///< areas, ties, machines' areas, injections
    int nm_ = 0;
    double t_s_ = 0.0;
    std::int64_t steps_ = 0;

    // Per machine (system per unit unless named otherwise).
    std::vector<int> machine_bus_;
    std::vector<bool> in_service_;
    std::vector<double> y_, m_, d_, s_ratio_, vmin_, vmax_;
    std::vector<double> p_ref_mw_, p_initial_mw_;

    // Inputs at the buses (per unit).
    Eigen::VectorXd p_fixed_;  ///< renewables - loads - Gs - Pbusinj (no frequency term)
    Eigen::VectorXd p_load_;   ///< frequency-sensitive load
    double renewables_mw_ = 0.0;

    // Network: K factored, observables = [P_e of machines; interchange of areas].
    DcModel dc_;
    Eigen::SparseMatrix<double> k_;
    std::unique_ptr<Eigen::SparseLU<Eigen::SparseMatrix<double>>> k_lu_;  // not movable itself
    Eigen::MatrixXd z_;  ///< n_obs x n_bus: observables per unit bus injection
    Eigen::MatrixXd g_;  ///< n_obs x n_machines: observables per rad of internal angle
    Eigen::VectorXd z_const_, z_inputs_, z_load_;
    bool inputs_dirty_ = true;

    Eigen::VectorXd x_;  ///< [delta, omega, x1, x2] per machine
    Eigen::VectorXd k1_, k2_, k3_, k4_, tmp_;
};

}  // namespace packetgrid::grid
