// SPDX-License-Identifier: MIT
// The AC model against the DC model and the droop formula, and the engine's AC grid.

#include <gtest/gtest.h>

#include <cmath>

#include "packetgrid/grid/dynamics.hpp"
#include "packetgrid/grid/matpower_reader.hpp"
#include "packetgrid/phasor/ac_grid_dynamics.hpp"
#include "packetgrid/phasor/transient_simulation.hpp"
#include "test_support.hpp"

namespace pg = packetgrid;

namespace {

pg::phasor::PlantModel classical(const pg::grid::MachineParams& mp, int row) {
    pg::phasor::PlantModel p;
    p.generator = row;
    p.name = std::to_string(row + 1);  // the case row, 1-based
    p.machine = pg::phasor::Gencls{mp.h_s, mp.d_pu};
    pg::phasor::Tgov1 t;
    t.r_pu = mp.r_pu;
    t.t1_s = mp.t1_s;
    t.t2_s = mp.t2_s;
    t.t3_s = mp.t3_s;
    t.vmin = 0.0;
    t.vmax = 2.0;
    p.governor = t;
    return p;
}

}  // namespace

// case11kundur with classical machines (H 5 s, D 2, x'd 0.3, TGOV1 with R 0.05 on 900 MVA)
// and no exciters, 50 MW more load at bus 7 at 1 s, loads at constant power. After 60 s
// both models sit at the droop formula's frequency, f0 (1 - (dP + dLoss) / sum S (1/R + D)):
// the DC model with dLoss = 0, the AC model with the growth of its losses, which it measures
// (generation minus load). The AC model meets its formula to 1 % of the deviation (what the
// governors' T3 = 7 s and the swings leave after 60 s, measured 0.1 %), and the two models
// differ by the losses' share of the step (measured 2.4 %; bar 4 %).
TEST(AcGrid, ClassicalMachinesSettleWhereTheDroopFormulaAndTheDcModelSay) {
    PG_REQUIRE_SHARED_CASES(cases);
    pg::grid::Case c = pg::grid::read_matpower(cases / "matpower/case11kundur.m");
    const pg::grid::MachineParams mp;  // the DC model's defaults
    pg::phasor::DynamicModels models;
    std::vector<pg::grid::MachineSpec> specs;
    for (std::size_t g = 0; g < c.generators.size(); ++g) {
        c.generators[g].zsource_x_pu = mp.xd_pu;
        models.plants.push_back(classical(mp, static_cast<int>(g)));
        specs.push_back({static_cast<int>(g), mp});
    }
    pg::phasor::TransientOptions o;
    o.step_s = 0.01;
    o.loads = pg::phasor::parse_load_model("zip:0,0,1", "loads");
    pg::phasor::TransientSimulation ac(c, models, o);
    auto losses = [&] {
        double gen = 0.0, load = 0.0;
        for (int m = 0; m < ac.machine_count(); ++m) gen += ac.pe_mw(m);
        for (int b = 0; b < ac.bus_count(); ++b) load += ac.load_mw(b) + ac.shunt_mw(b);
        return gen - load;
    };
    const double loss0 = losses();
    pg::grid::GridOptions go;
    go.load_damping = 0.0;
    pg::grid::GridDynamics dc(c, specs, go);
    dc.initialize();
    const int bus7 = c.bus_index(7);
    ac.advance_to(1.0);
    for (int k = 0; k < 100; ++k) dc.step();
    pg::phasor::Event step;
    step.kind = pg::phasor::Event::Kind::kLoadStep;
    step.bus = bus7;
    step.delta_mw = 50.0;
    ac.apply_now({step});
    dc.step_load({bus7}, 50.0);
    ac.advance_to(61.0);
    for (int k = 0; k < 6000; ++k) dc.step();

    double gain_mw_per_pu = 0.0;  // sum S (1/R + D)
    for (const auto& g : c.generators) gain_mw_per_pu += g.mbase_mva * (1.0 / mp.r_pu + mp.d_pu);
    const double dloss = losses() - loss0;
    const double df_ac_formula = -60.0 * (50.0 + dloss) / gain_mw_per_pu;
    const double df_dc_formula = -60.0 * 50.0 / gain_mw_per_pu;
    double num = 0.0, den = 0.0;
    for (int m = 0; m < ac.machine_count(); ++m) {
        num += ac.inertia_mws(m) * (ac.omega_pu(m) - 1.0);
        den += ac.inertia_mws(m);
    }
    const double df_ac = 60.0 * num / den, df_dc = dc.f_coi_hz() - 60.0;
    EXPECT_NEAR(df_ac, df_ac_formula, 0.01 * std::abs(df_ac_formula));
    EXPECT_NEAR(df_dc, df_dc_formula, 0.01 * std::abs(df_dc_formula));
    EXPECT_GT(dloss, 0.0);
    EXPECT_NEAR(df_ac, df_dc, 0.04 * std::abs(df_dc));
}

// The engine's AC grid on synth161: steady at t = 0 (every machine at its dispatch, the tie
// at its schedule), and a VPP injection moves the machines' output by what it injects, less
// the change in losses.
TEST(AcGrid, Synth161StartsSteadyAndMeetsAnInjectionWithItsMachines) {
    const pg::grid::Case c =
        pg::grid::read_matpower(pg::testing::source_dir() / "data/cases/synth161.m");
    std::vector<pg::grid::MachineSpec> specs;
    for (std::size_t g = 0; g < c.generators.size(); ++g)
        if (!c.generators[g].is_renewable()) specs.push_back({static_cast<int>(g), {}});
    pg::phasor::AcGridDynamics grid(c, specs, {}, std::nullopt,
                                    pg::phasor::parse_load_model("zip:0,0,1,1,0,0", "loads"));
    const int battery = grid.add_injection({124});
    grid.initialize();
    for (int k = 0; k < 100; ++k) grid.step();
    EXPECT_NEAR(grid.f_coi_hz(), 60.0, 1e-9);
    for (int m = 0; m < grid.machines(); ++m)
        EXPECT_NEAR(grid.machine_pe_mw(m), grid.machine_p_initial_mw(m), 1e-6);
    EXPECT_NEAR(grid.p_tie_mw(0), grid.p_tie_scheduled_mw(0), 1e-6);
    const auto v = grid.voltage_range_pu();
    ASSERT_TRUE(v.has_value());
    EXPECT_GT(v->first, 0.95);
    EXPECT_LT(v->second, 1.05);
    // 20 MW from the battery for 60 s: the machines give up 20 MW less the loss change (the
    // frequency term of load_damping is a fraction of a MW at the settled deviation).
    double before = 0.0;
    for (int m = 0; m < grid.machines(); ++m) before += grid.machine_pe_mw(m);
    grid.set_injection_mw(battery, 20.0);
    for (int k = 0; k < 6000; ++k) grid.step();
    double after = 0.0;
    for (int m = 0; m < grid.machines(); ++m) after += grid.machine_pe_mw(m);
    EXPECT_NEAR(before - after, 20.0, 1.0);
    EXPECT_LT(grid.f_coi_hz(), 60.1);
    EXPECT_GT(grid.f_coi_hz(), 60.0);
}
