// SPDX-License-Identifier: MIT
#pragma once

// The engine's grid in AC phasor dynamics ([grid] model = "ac"): the same case, machines,
// VPP injections, load steps and trips as the DC model (grid::GridDynamics), run by the
// phasor solver. Machines get a GENROU with a SEXS exciter and a TGOV1 governor built from
// their [[grid.machine]] parameters (H, D, x'd, R, T1-T3, Dt) and the typical values of
// typical_plant(), or the models of a DYR file. Renewables hold their power-flow P and Q
// (their buses are PV in the power flow); VPPs are constant-power injections at their buses; loads
// are constant impedance with the [grid] load_damping frequency term. Area frequency is the centre
// of inertia of the area's machines.

#include <memory>
#include <optional>

#include "packetgrid/grid/dynamics.hpp"
#include "packetgrid/grid/grid_model.hpp"
#include "packetgrid/phasor/dynamic_models.hpp"
#include "packetgrid/phasor/dyr_reader.hpp"
#include "packetgrid/phasor/transient_simulation.hpp"

namespace packetgrid::phasor {

/// A machine's plant from the DC model's parameters: GENROU with Kundur's per-unit data
/// (Xd 1.8, Xq 1.7, X'q 0.55, Xl 0.2, T'do 8, T''do 0.03, T'qo 0.4, T''qo 0.05 s, no
/// saturation) around the given x'd (X''d = 5/6 x'd), H and D; a SEXS exciter (TA/TB 0.1,
/// TB 10 s, K 100, TE 0.05 s, EFD 0-5 pu); and TGOV1 with R, T1-T3, Dt and valve limits at
/// the generator's Pmin/Pmax over mBase. docs/dynamics.md, "In the engine", lists them.
PlantModel typical_plant(const grid::MachineParams& params, const grid::Generator& gen, int row);

class AcGridDynamics final : public grid::GridModel {
  public:
    /// `machines` as for grid::GridDynamics; with `dyr` the machines' models come from it
    /// (every machine must have one), else from typical_plant().
    AcGridDynamics(grid::Case c,
                   std::vector<grid::MachineSpec> machines,
                   const grid::GridOptions& options,
                   const std::optional<DyrFile>& dyr,
                   const LoadModel& loads);
    ~AcGridDynamics() override;

    int add_injection(const std::vector<int>& bus_numbers) override;
    void set_injection_mw(int handle, double p_mw) override;
    void initialize() override;
    void step() override;
    void set_p_ref_mw(int machine, double p_mw) override;
    void step_load(const std::vector<int>& bus_rows, double delta_mw) override;
    void trip_machine(int machine) override;
    void trip_branch(int branch_row) override;

    double time_s() const override { return t_s_; }
    double f_coi_hz() const override;
    double area_f_hz(int area) const override;
    double p_tie_mw(int area) const override;
    double p_tie_scheduled_mw(int area) const override;
    double machine_pe_mw(int machine) const override;
    double machine_pm_mw(int machine) const override;
    double machine_p_ref_mw(int machine) const override;
    double machine_p_initial_mw(int machine) const override;
    bool machine_in_service(int machine) const override;
    double load_mw() const override;
    double renewables_mw() const override { return renewables_mw_; }
    Eigen::VectorXd metered_injection_mw() const override;
    std::vector<double> branch_flows_mw() const override;
    std::optional<std::pair<double, double>> voltage_range_pu() const override;

    int machines() const override { return static_cast<int>(specs_.size()); }
    int machine_area(int machine) const override { return book_.machine_area(machine); }
    const std::string& machine_name(int machine) const override;
    const grid::Generator& machine_generator(int machine) const override;
    const std::vector<int>& area_numbers() const override { return book_.area_numbers(); }
    int area_index(int number) const override { return book_.area_index(number); }
    double natural_bias_mw_per_hz(int area) const override;
    const grid::Case& grid_case() const override { return case_; }
    const grid::GridOptions& options() const override { return options_; }

    /// The solver underneath (for its statistics).
    const TransientSimulation& simulation() const { return *sim_; }

  private:
    std::vector<double> area_losses_mw() const;
    void apply_bus_injections();
    double frequency_of(const std::vector<int>& machines) const;

    grid::Case case_;  ///< renewables kept, as the DC model's
    std::vector<grid::MachineSpec> specs_;
    grid::GridOptions options_;
    grid::GridBookkeeping book_;  ///< areas, ties, machines' areas, injections
    LoadModel loads_;
    DynamicModels models_;
    std::vector<int> plant_of_machine_;
    std::unique_ptr<TransientSimulation> sim_;
    std::vector<double> renewable_mw_;  ///< per bus
    double renewables_mw_ = 0.0;
    std::vector<double> p_ref_mw_, p_initial_mw_;
    std::vector<double> loss_allowance_mw_;  ///< per area, at the initial operating point
    std::vector<bool> tripped_;
    double t_s_ = 0.0;
    std::int64_t steps_ = 0;
};

}  // namespace packetgrid::phasor
