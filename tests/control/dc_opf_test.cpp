// SPDX-License-Identifier: MIT
// DC OPF against MATPOWER's stored solutions (../shared/cases/reference).
#include "packetgrid/control/dc_opf.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/grid/matpower_reader.hpp"
#include "test_support.hpp"

namespace packetgrid::control {
namespace {

TEST(DcOpf, MatchesMatpowersStoredSolutionOfTCase9Opf) {
    PG_REQUIRE_SHARED_CASES(dir);
    // A version 1 case with piecewise-linear and linear costs and a 40 MW line limit.
    const auto c = grid::read_matpower(dir / "matpower" / "t_case9_opf.m");
    const auto r = solve_dc_opf(c);
    ASSERT_EQ(r.status, QpStatus::kSolved);
    double f = 0.0;
    std::ifstream(dir / "reference" / "t_case9_opf_soln_dcopf_f.txt") >> f;
    // MATPOWER's stored point sits 5e-5 MW outside gen 1's Pmin (its interior-point
    // tolerance) at 54 $/MWh of marginal cost: 3e-3 $/h covers that and the 6 printed digits.
    EXPECT_NEAR(r.objective, f, 3e-3);
    const auto gen =
        testing::read_numeric_csv(dir / "reference" / "t_case9_opf_soln_dcopf_gen.csv");
    ASSERT_EQ(gen.size(), c.generators.size());
    for (std::size_t g = 0; g < gen.size(); ++g)
        EXPECT_NEAR(r.pg_mw[g], gen[g][1], 1e-4) << "generator " << g;  // same 5e-5 MW
}

TEST(DcOpf, MatchesMatpowersObjectivesOnCase9Case14Case39) {
    PG_REQUIRE_SHARED_CASES(dir);
    // matpower_summary.txt prints f with 4 decimals.
    for (const auto& [name, f] : std::vector<std::pair<std::string, double>>{
             {"case9", 5216.0266}, {"case14", 7642.5918}, {"case39", 41263.9408}}) {
        const auto c = grid::read_matpower(dir / "matpower" / (name + ".m"));
        const auto r = solve_dc_opf(c);
        ASSERT_EQ(r.status, QpStatus::kSolved) << name;
        EXPECT_NEAR(r.objective, f, 1e-4 + 1e-9 * f) << name;
        double sum = 0.0, load = 0.0;
        for (double p : r.pg_mw) sum += p;
        for (const auto& b : c.buses) load += b.pd_mw + b.gs_mw;
        EXPECT_NEAR(sum, load, 1e-6) << name;  // lossless DC balance
    }
}

TEST(DcOpf, Synth161sDispatchIsItsOwnOptimum) {
    // The synthetic case's costs put every dispatchable machine's marginal cost at 40 $/MWh at
    // its Pg, with no line binding, so the OPF (the MPC's schedule P_G^r) returns the dispatch.
    // 1e-4 MW: the IPM stops at 1e-9 relative complementarity, far inside that.
    const auto c = grid::read_matpower(PACKETGRID_SOURCE_DIR "/data/cases/synth161.m");
    const auto r = solve_dc_opf(c);
    ASSERT_EQ(r.status, QpStatus::kSolved);
    double objective = 0.0;
    for (std::size_t g = 0; g < c.generators.size(); ++g) {
        EXPECT_NEAR(r.pg_mw[g], c.generators[g].pg_mw, 1e-4) << c.generators[g].name;
        const auto& k = c.gencost[g].coefficients;
        const double p = c.generators[g].pg_mw;
        objective += k[0] * p * p + k[1] * p + k[2];
    }
    EXPECT_NEAR(r.objective, objective, 1e-6 * objective);
}

TEST(DcOpf, RefusesACaseWithoutCosts) {
    PG_REQUIRE_SHARED_CASES(dir);
    const auto c = grid::read_matpower(dir / "matpower" / "case11kundur.m");
    EXPECT_THROW(solve_dc_opf(c), core::ConfigError);
}

}  // namespace
}  // namespace packetgrid::control
