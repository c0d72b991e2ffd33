// SPDX-License-Identifier: MIT
// Closed-form frequency checks (docs/grid.md, "Closed-form checks") on the DC-classical model,
// and the bookkeeping it shares with the AC model.

#include "packetgrid/grid/dynamics.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <numeric>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/grid/grid_bookkeeping.hpp"
#include "packetgrid/grid/matpower_reader.hpp"
#include "test_support.hpp"

namespace pg = packetgrid;

namespace {

// Kundur's machines: 900 MVA, x'd 0.3, H 6.5 / 6.175 (kundur_full.dyr), R 0.05.
pg::grid::GridDynamics kundur(const std::filesystem::path& dir,
                              double d_pu,
                              double load_damping,
                              bool two_areas = false) {
    auto c = pg::grid::read_matpower(dir / "matpower" / "case11kundur.m");
    if (two_areas)
        for (int b : {3, 4, 9, 10, 11}) c.buses[c.bus_index(b)].area = 2;
    std::vector<pg::grid::MachineSpec> m;
    for (int g = 0; g < 4; ++g) {
        pg::grid::MachineSpec s;
        s.generator = g;
        s.params.h_s = g < 2 ? 6.5 : 6.175;
        s.params.d_pu = d_pu;
        s.params.xd_pu = 0.3;
        s.params.r_pu = 0.05;
        s.params.t1_s = 0.49;
        m.push_back(s);
    }
    pg::grid::GridOptions o;
    o.load_damping = load_damping;
    pg::grid::GridDynamics grid(c, m, o);
    grid.initialize();
    return grid;
}

void run_for(pg::grid::GridDynamics& g, double seconds) {
    const auto n = static_cast<int>(std::lround(seconds / g.options().step_s));
    for (int k = 0; k < n; ++k) g.step();
}

TEST(GridDynamics, InitialStateIsTheDcPowerFlow) {
    PG_REQUIRE_SHARED_CASES(dir);
    auto g = kundur(dir, 2.0, 1.0);
    // docs/grid.md, "Equations": the DC power flow's outputs and tie flow at t = 0.
    EXPECT_NEAR(g.machine_pe_mw(2), 634.0, 1e-9);  // REF machine takes the DC residual
    for (int i : {0, 1, 3}) EXPECT_NEAR(g.machine_pe_mw(i), 700.0, 1e-9);
    EXPECT_NEAR(g.f_coi_hz(), 60.0, 0.0);
}

TEST(GridDynamics, NoEventStaysFlat) {
    PG_REQUIRE_SHARED_CASES(dir);
    auto g = kundur(dir, 2.0, 1.0, true);
    run_for(g, 600.0);
    // Steady state to rounding: 60,000 RK4 steps of an exact equilibrium drift only by
    // floating-point noise.
    EXPECT_NEAR(g.f_coi_hz(), 60.0, 1e-9);
    EXPECT_NEAR(g.p_tie_mw(0) - g.p_tie_scheduled_mw(0), 0.0, 1e-6);
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(g.machine_pe_mw(i), g.machine_p_initial_mw(i), 1e-6);
}

// +100 MW at bus 9: df = -dP / sum(S_i (1/R + D)) on the system base (docs/grid.md, "Closed-form
// checks").
TEST(GridDynamics, KundurLoadStepSettlesWhereDroopSays) {
    PG_REQUIRE_SHARED_CASES(dir);
    struct Case {
        double d_pu, expected_hz;
    };
    for (const Case& k : {Case{0.0, -60.0 / 720.0}, Case{2.0, -60.0 / 792.0}}) {
        auto g = kundur(dir, k.d_pu, 0.0, true);
        const double tie0 = g.p_tie_mw(0);
        g.step_load({g.grid_case().bus_index(9)}, 100.0);
        // D = 0 leaves an undamped inter-area swing (docs/grid.md, "Damping"), so average the
        // tail over many swing periods instead of reading one instant.
        run_for(g, 120.0);
        double f = 0.0, tie = 0.0, pe[4] = {0, 0, 0, 0};
        const int n = 20000;
        for (int s = 0; s < n; ++s) {
            g.step();
            f += g.f_coi_hz() / n;
            tie += g.p_tie_mw(0) / n;
            for (int i = 0; i < 4; ++i) pe[i] += g.machine_pe_mw(i) / n;
        }
        // -0.0833 Hz and -0.0758 Hz; the averaging window leaves < 0.1 mHz of swing.
        EXPECT_NEAR(f - 60.0, k.expected_hz, 1e-4) << "D = " << k.d_pu;
        for (int i = 0; i < 4; ++i)
            EXPECT_NEAR(pe[i] - g.machine_p_initial_mw(i), 25.0, 0.5) << "machine " << i;
        EXPECT_NEAR(tie - tie0, 50.0, 1.0);
    }
}

TEST(GridDynamics, KundurWithDampingMatchesExactlyAfterSettling) {
    PG_REQUIRE_SHARED_CASES(dir);
    auto g = kundur(dir, 2.0, 0.0, true);
    g.step_load({g.grid_case().bus_index(9)}, 100.0);
    run_for(g, 300.0);
    EXPECT_NEAR(g.f_coi_hz() - 60.0, -60.0 / 792.0, 1e-6);
    for (int i = 0; i < 4; ++i)
        EXPECT_NEAR(g.machine_pe_mw(i) - g.machine_p_initial_mw(i), 25.0, 1e-3);
}

// Two areas with different droops: df = -(dPL1 + dPL2) / (b1 + b2) and
// dP_tie,12 = (dPL2 b1 - dPL1 b2) / (b1 + b2).
TEST(GridDynamics, TwoAreaSteadyStateMatchesTheFormula) {
    PG_REQUIRE_SHARED_CASES(dir);
    auto c = pg::grid::read_matpower(dir / "matpower" / "case11kundur.m");
    for (int b : {3, 4, 9, 10, 11}) c.buses[c.bus_index(b)].area = 2;
    std::vector<pg::grid::MachineSpec> m;
    for (int i = 0; i < 4; ++i) {
        pg::grid::MachineSpec s;
        s.generator = i;
        s.params.r_pu = i < 2 ? 0.05 : 0.08;
        s.params.d_pu = 1.0;
        m.push_back(s);
    }
    pg::grid::GridOptions o;
    o.load_damping = 0.0;
    pg::grid::GridDynamics g(c, m, o);
    g.initialize();
    const double tie0 = g.p_tie_mw(0);
    g.step_load({c.bus_index(7)}, 60.0);  // area 1
    g.step_load({c.bus_index(9)}, 30.0);  // area 2
    run_for(g, 400.0);
    const double b1 = 2 * 900 * (1 / 0.05 + 1.0), b2 = 2 * 900 * (1 / 0.08 + 1.0);  // MW/pu
    EXPECT_NEAR(g.f_coi_hz() - 60.0, -60.0 * 90.0 / (b1 + b2), 1e-6);
    EXPECT_NEAR(g.p_tie_mw(0) - tie0, (30.0 * b1 - 60.0 * b2) / (b1 + b2), 1e-3);
    EXPECT_NEAR(g.natural_bias_mw_per_hz(0), b1 / 60.0, 1e-9);
}

TEST(GridDynamics, LineTripRefactorsAndKeepsEnergyBalance) {
    PG_REQUIRE_SHARED_CASES(dir);
    auto g = kundur(dir, 2.0, 1.0, true);
    // One of the two 7-8 circuits (rows 8 and 9 of case11kundur) trips.
    g.trip_branch(8);
    run_for(g, 200.0);
    double pe = 0.0;
    for (int i = 0; i < 4; ++i) pe += g.machine_pe_mw(i);
    EXPECT_NEAR(pe, 2734.0, 1e-6);  // lossless DC network: generation equals load
    EXPECT_NEAR(g.f_coi_hz(), 60.0, 1e-6);
    const auto flows = g.branch_flows_mw();
    EXPECT_EQ(flows[8], 0.0);
}

TEST(GridDynamics, GeneratorTripIsPickedUpByTheOthers) {
    PG_REQUIRE_SHARED_CASES(dir);
    auto g = kundur(dir, 2.0, 0.0, true);
    const double lost = g.machine_pe_mw(3);
    g.trip_machine(3);
    run_for(g, 300.0);
    // The three remaining machines share the lost 700 MW in proportion to 1/R + D.
    EXPECT_NEAR(g.f_coi_hz() - 60.0, -60.0 * lost / (3 * 900 * 22.0), 1e-6);
    for (int i = 0; i < 3; ++i)
        EXPECT_NEAR(g.machine_pe_mw(i) - g.machine_p_initial_mw(i), lost / 3.0, 1e-3);
}

}  // namespace

namespace {

// synth161 (data/cases/synth161.m): areas 1 and 2 joined by three tie lines; its machines
// are the generators that are not renewable.
struct Synth161 {
    pg::grid::Case c = pg::grid::read_matpower(pg::testing::source_dir() / "data/cases/synth161.m");
    std::vector<pg::grid::MachineSpec> machines() const {
        std::vector<pg::grid::MachineSpec> m;
        for (std::size_t g = 0; g < c.generators.size(); ++g)
            if (!c.generators[g].is_renewable()) m.push_back({static_cast<int>(g), {}});
        return m;
    }
};

std::string refusal(const std::function<void()>& f) {
    try {
        f();
    } catch (const pg::core::ConfigError& e) {
        return e.what();
    }
    return "";
}

}  // namespace

TEST(GridBookkeeping, AreasTiesAndMachineAreasFollowTheBuses) {
    const Synth161 s;
    const pg::grid::GridBookkeeping book(s.c, s.machines());
    EXPECT_EQ(book.area_numbers(), (std::vector<int>{1, 2}));
    EXPECT_EQ(book.area_index(2), 1);
    EXPECT_EQ(book.area_index(3), -1);
    // Each tie line is listed by both its areas, leaving the one its from end is in.
    std::map<int, double> sign_sum;
    for (int a = 0; a < 2; ++a) {
        EXPECT_EQ(book.ties(a).size(), 3u);
        for (const pg::grid::TieLine& t : book.ties(a)) {
            const pg::grid::Branch& br = s.c.branches[static_cast<std::size_t>(t.branch)];
            EXPECT_EQ(book.bus_area(s.c.bus_index(t.sign > 0 ? br.f_bus : br.t_bus)), a);
            EXPECT_NE(book.bus_area(s.c.bus_index(br.f_bus)),
                      book.bus_area(s.c.bus_index(br.t_bus)));
            sign_sum[t.branch] += t.sign;
        }
    }
    for (const auto& [branch, sum] : sign_sum) EXPECT_EQ(sum, 0.0) << branch;
    const auto machines = s.machines();
    for (int m = 0; m < static_cast<int>(machines.size()); ++m) {
        const pg::grid::Generator& g = book.machine_generator(s.c, m);
        EXPECT_EQ(&g, &s.c.generators[static_cast<std::size_t>(
                          machines[static_cast<std::size_t>(m)].generator)]);
        EXPECT_EQ(book.machine_area(m), book.bus_area(s.c.bus_index(g.bus)));
    }
    double load = 0.0;
    for (const pg::grid::Bus& b : s.c.buses) load += b.pd_mw;
    // Two partial sums against one: rounding of a few ulps of the 609 MW total.
    EXPECT_NEAR(book.area_load_mw(s.c, 0) + book.area_load_mw(s.c, 1), load, 1e-9);
}

TEST(GridBookkeeping, AnInjectionsTwoViewsAgreeAndItsValueLeavesTheLoads) {
    Synth161 s;
    pg::grid::GridBookkeeping book(s.c, s.machines());
    const int a = book.add_injection(s.c, {124});
    const int b = book.add_injection(s.c, {10, 20, 20});  // a bus named twice takes two shares
    EXPECT_TRUE(book.set_injection_mw(a, -60.0));
    EXPECT_FALSE(book.set_injection_mw(a, -60.0));
    EXPECT_TRUE(book.set_injection_mw(b, 30.0));
    const std::vector<double> sparse = book.injection_per_bus_mw();
    Eigen::VectorXd dense = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(s.c.buses.size()));
    book.add_injections_pu(dense, s.c.base_mva);
    // The views add the same shares in another order: equal to a few ulps of 60 MW.
    for (std::size_t k = 0; k < sparse.size(); ++k)
        EXPECT_NEAR(sparse[k], dense[static_cast<Eigen::Index>(k)] * s.c.base_mva, 1e-12) << k;
    EXPECT_DOUBLE_EQ(sparse[static_cast<std::size_t>(s.c.bus_index(124))], -60.0);
    EXPECT_DOUBLE_EQ(sparse[static_cast<std::size_t>(s.c.bus_index(20))], 20.0);
    // And leave the loads of a power flow that holds them, to the same few ulps.
    pg::grid::Case pf = s.c;
    book.take_injections_from_loads(pf);
    for (std::size_t k = 0; k < sparse.size(); ++k)
        EXPECT_NEAR(pf.buses[k].pd_mw, s.c.buses[k].pd_mw - sparse[k], 1e-12) << k;
    EXPECT_NE(refusal([&] { book.add_injection(s.c, {}); }).find("needs at least one bus"),
              std::string::npos);
    EXPECT_NE(
        refusal([&] { book.add_injection(s.c, {9999}); }).find("grid: bus 9999 does not exist"),
        std::string::npos);
}

TEST(GridBookkeeping, ALoadStepIsSharedByTheBusesLoads) {
    Synth161 s;
    std::vector<int> rows;  // the first three buses with load
    for (int k = 0; k < static_cast<int>(s.c.buses.size()) && rows.size() < 3; ++k)
        if (s.c.buses[static_cast<std::size_t>(k)].pd_mw > 0.0) rows.push_back(k);
    const double total = s.c.buses[static_cast<std::size_t>(rows[0])].pd_mw +
                         s.c.buses[static_cast<std::size_t>(rows[1])].pd_mw +
                         s.c.buses[static_cast<std::size_t>(rows[2])].pd_mw;
    const pg::grid::Case before = s.c;
    const std::vector<double> parts = pg::grid::share_load_step(s.c, rows, 30.0);
    ASSERT_EQ(parts.size(), 3u);
    for (std::size_t k = 0; k < 3; ++k) {
        const auto row = static_cast<std::size_t>(rows[k]);
        EXPECT_DOUBLE_EQ(parts[k], 30.0 * before.buses[row].pd_mw / total);
        EXPECT_DOUBLE_EQ(s.c.buses[row].pd_mw, before.buses[row].pd_mw + parts[k]);
    }
    // Three rounded shares summed: within a few ulps of 30 MW.
    EXPECT_NEAR(std::accumulate(parts.begin(), parts.end(), 0.0), 30.0, 1e-12);
    // Buses without load share evenly.
    pg::grid::Case empty = before;
    for (int r : rows) empty.buses[static_cast<std::size_t>(r)].pd_mw = 0.0;
    for (double part : pg::grid::share_load_step(empty, rows, 30.0)) EXPECT_DOUBLE_EQ(part, 10.0);
}

TEST(GridBookkeeping, RefusesMachinesTheCaseDoesNotHave) {
    const Synth161 s;
    auto machines = s.machines();
    machines.push_back({static_cast<int>(s.c.generators.size()), {}});
    EXPECT_NE(
        refusal([&] { pg::grid::GridBookkeeping(s.c, machines); }).find("is not a generator of"),
        std::string::npos);
    machines.pop_back();
    machines[0].params.r_pu = 0.0;
    EXPECT_NE(refusal([&] { pg::grid::GridBookkeeping(s.c, machines); }).find("r_pu"),
              std::string::npos);
    machines.erase(machines.begin());
    EXPECT_NE(refusal([&] {
                  pg::grid::GridBookkeeping(s.c, machines);
              }).find("is neither renewable nor a machine of the grid"),
              std::string::npos);
}
