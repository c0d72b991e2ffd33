// SPDX-License-Identifier: MIT
// DC and AC power flow and PTDF against MATPOWER's results in ../shared/cases/reference
// (computed with MATPOWER 8.1.1-dev in Octave; see ../shared/cases/README.md).

#include "packetgrid/grid/power_flow.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "packetgrid/grid/matpower_reader.hpp"
#include "test_support.hpp"

namespace pg = packetgrid;
using pg::testing::read_numeric_csv;

namespace {

// The reference CSVs print 6 decimals, so a value can be off by half a unit of the last
// printed digit (5e-7) plus our own solution error (1e-10): 1e-6 absolute near zero,
// 1e-6 relative otherwise, as the issue asks.
void expect_close(double ours, double ref, const std::string& what) {
    EXPECT_LE(std::abs(ours - ref), 1e-6 * std::max(1.0, std::abs(ref)))
        << what << ": ours " << ours << ", MATPOWER " << ref;
}

class ReferenceCase : public ::testing::TestWithParam<const char*> {};

TEST_P(ReferenceCase, DcAnglesAndFlowsEqualMatpower) {
    PG_REQUIRE_SHARED_CASES(dir);
    const std::string name = GetParam();
    const auto c = pg::grid::read_matpower(dir / "matpower" / (name + ".m"));
    const auto r = pg::grid::solve_dc_power_flow(c);
    const auto bus = read_numeric_csv(dir / "reference" / (name + "_dcpf_bus.csv"));
    ASSERT_EQ(bus.size(), c.buses.size());
    for (std::size_t i = 0; i < bus.size(); ++i) {
        ASSERT_EQ(c.buses[i].number, static_cast<int>(bus[i][0]));
        expect_close(r.va_deg[i], bus[i][1], name + " bus " + std::to_string(c.buses[i].number));
    }
    const auto br = read_numeric_csv(dir / "reference" / (name + "_dcpf_branch.csv"));
    ASSERT_EQ(br.size(), c.branches.size());
    for (std::size_t l = 0; l < br.size(); ++l)
        expect_close(r.pf_mw[l], br[l][2], name + " branch row " + std::to_string(l + 1));
}

TEST_P(ReferenceCase, AcVoltagesEqualMatpower) {
    PG_REQUIRE_SHARED_CASES(dir);
    const std::string name = GetParam();
    const auto c = pg::grid::read_matpower(dir / "matpower" / (name + ".m"));
    const auto r = pg::grid::solve_ac_power_flow(c);
    ASSERT_TRUE(r.converged) << name << ": mismatch " << r.max_mismatch_pu;
    const auto bus = read_numeric_csv(dir / "reference" / (name + "_acpf_bus.csv"));
    ASSERT_EQ(bus.size(), c.buses.size());
    for (std::size_t i = 0; i < bus.size(); ++i) {
        // Issue tolerances: 1e-6 pu and 1e-4 deg (the CSV rounds to 5e-7).
        EXPECT_NEAR(r.vm_pu[i], bus[i][1], 1e-6) << name << " bus " << bus[i][0];
        EXPECT_NEAR(r.va_deg[i], bus[i][2], 1e-4) << name << " bus " << bus[i][0];
    }
}

INSTANTIATE_TEST_SUITE_P(Matpower,
                         ReferenceCase,
                         ::testing::Values("case9", "case14", "case39", "case11kundur"));

TEST(Ptdf, EqualsMatpowerMakePtdfOnCase14) {
    PG_REQUIRE_SHARED_CASES(dir);
    const auto c = pg::grid::read_matpower(dir / "matpower" / "case14.m");
    const Eigen::MatrixXd h = pg::grid::make_ptdf(c);
    const auto ref = read_numeric_csv(dir / "reference" / "case14_ptdf.csv");
    ASSERT_EQ(ref.size(), 20u);
    ASSERT_EQ(h.rows(), 20);
    ASSERT_EQ(h.cols(), 14);
    // The CSV prints 8 decimals.
    for (Eigen::Index l = 0; l < h.rows(); ++l)
        for (Eigen::Index b = 0; b < h.cols(); ++b)
            EXPECT_NEAR(h(l, b), ref[static_cast<std::size_t>(l)][static_cast<std::size_t>(b)],
                        1e-8)
                << "branch " << l + 1 << " bus " << b + 1;
}

TEST(Ptdf, ReproducesDcFlowsOfAnInjectionChange) {
    PG_REQUIRE_SHARED_CASES(dir);
    auto c = pg::grid::read_matpower(dir / "matpower" / "case39.m");
    const Eigen::MatrixXd h = pg::grid::make_ptdf(c);
    const auto before = pg::grid::solve_dc_power_flow(c);
    c.buses[c.bus_index(16)].pd_mw += 100.0;  // taken up by the REF generator
    const auto after = pg::grid::solve_dc_power_flow(c);
    const int col = c.bus_index(16);
    for (std::size_t l = 0; l < c.branches.size(); ++l)
        EXPECT_NEAR(after.pf_mw[l] - before.pf_mw[l], -100.0 * h(static_cast<Eigen::Index>(l), col),
                    1e-9)
            << "branch row " << l + 1;
}

// The other cases of matpower_summary.txt: the REF generator's DC output and the largest
// flow. Their per-bus values are not stored; these two numbers are.
TEST(DcPowerFlow, MatchesMatpowerSummaryOfLargerCases) {
    PG_REQUIRE_SHARED_CASES(dir);
    struct Expected {
        const char* name;
        double slack_pg_mw, max_abs_pf_mw;
    };
    for (const Expected& e :
         {Expected{"case24_ieee_rts", 136.0, 382.8501}, Expected{"case118", 381.0, 450.0},
          Expected{"case145", 9601.370, 2870.0157},
          Expected{"case_ACTIVSg200", 371.790, 371.790}}) {
        const auto c = pg::grid::read_matpower(dir / "matpower" / (std::string(e.name) + ".m"));
        const auto r = pg::grid::solve_dc_power_flow(c);
        double max_pf = 0.0;
        for (double f : r.pf_mw) max_pf = std::max(max_pf, std::abs(f));
        double slack = 0.0;
        for (std::size_t g = 0; g < c.generators.size(); ++g)
            if (c.generators[g].in_service &&
                c.buses[static_cast<std::size_t>(c.bus_index(c.generators[g].bus))].type ==
                    pg::grid::BusType::kRef) {
                slack += r.pg_mw[g];  // the summary prints the REF bus's total
            }
        // The summary prints 3-4 decimals.
        EXPECT_NEAR(slack, e.slack_pg_mw, 1e-3) << e.name;
        EXPECT_NEAR(max_pf, e.max_abs_pf_mw, 1e-3) << e.name;
    }
}

}  // namespace
