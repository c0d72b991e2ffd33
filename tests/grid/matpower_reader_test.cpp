// SPDX-License-Identifier: MIT
#include "packetgrid/grid/matpower_reader.hpp"

#include <gtest/gtest.h>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/grid/power_flow.hpp"
#include "test_support.hpp"

namespace pg = packetgrid;

namespace {

// A small, valid v2 case; tests break one thing at a time.
std::string tiny(const std::string& bus_rows,
                 const std::string& branch_rows,
                 const std::string& gen_rows = "\t1\t50\t0\t99\t-99\t1\t100\t1\t100\t0;\n") {
    return "function mpc = tiny\n% a comment\nmpc.version = '2';\nmpc.baseMVA = 100;\n"
           "mpc.bus = [\n" +
           bus_rows + "];\nmpc.gen = [\n" + gen_rows + "];\nmpc.branch = [\n" + branch_rows +
           "];\n";
}
const std::string kBuses =
    "\t1\t3\t0\t0\t0\t0\t1\t1\t0\t230\t1\t1.1\t0.9;\n"
    "\t7\t1\t50\t10\t0\t0\t1\t1\t0\t230\t1\t1.1\t0.9;\n";
const std::string kLine = "\t1\t7\t0.01\t0.1\t0\t100\t100\t100\t0\t0\t1\t-360\t360;\n";

std::string error_of(const std::string& text) {
    try {
        pg::grid::parse_matpower(text, "tiny.m");
    } catch (const pg::core::ConfigError& e) {
        return e.what();
    }
    return "";
}

TEST(MatpowerReader, ReadsNonConsecutiveBusesInfAndComments) {
    const auto c = pg::grid::parse_matpower(
        tiny(kBuses, "\t1\t7\t0.01\t0.1\t0\tInf\t0\t0\t0\t0\t1\t-360\t360; % rated Inf\n"),
        "tiny.m");
    ASSERT_EQ(c.buses.size(), 2u);
    EXPECT_EQ(c.bus_index(7), 1);
    EXPECT_TRUE(std::isinf(c.branches[0].rate_a_mva));
    EXPECT_EQ(c.branches[0].line, 13);
    const auto r = pg::grid::solve_dc_power_flow(c);
    EXPECT_NEAR(r.pf_mw[0], 50.0, 1e-12);
    EXPECT_NEAR(r.va_deg[1], -50.0 / 100.0 * 0.1 * 180.0 / M_PI, 1e-12);
}

TEST(MatpowerReader, SyntaxErrorNamesFileAndLine) {
    const std::string e = error_of(tiny(kBuses, "\t1\t7\t0.01\t0.1x\t0\n"));
    EXPECT_NE(e.find("tiny.m:13"), std::string::npos) << e;
    EXPECT_NE(e.find("syntax error"), std::string::npos) << e;
    EXPECT_NE(error_of(tiny(kBuses, kLine) + "mpc.gencost = [ 2 0 0\n").find("not closed"),
              std::string::npos);
}

TEST(MatpowerReader, RaggedMatrixIsRefused) {
    const std::string e = error_of(tiny(kBuses + "\t9\t1\t0\t0;\n", kLine));
    EXPECT_NE(e.find("row 3 has 4 values"), std::string::npos) << e;
}

TEST(MatpowerReader, BranchToMissingBusNamesRowAndLine) {
    const std::string e =
        error_of(tiny(kBuses, "\t1\t8\t0.01\t0.1\t0\t100\t100\t100\t0\t0\t1\t-360\t360;\n"));
    EXPECT_NE(e.find("tiny.m:13"), std::string::npos) << e;
    EXPECT_NE(e.find("branch row 1 (1-8): bus 8 does not exist"), std::string::npos) << e;
}

TEST(MatpowerReader, DuplicateBusNumbersAreRefused) {
    const std::string e =
        error_of(tiny(kBuses + "\t7\t1\t0\t0\t0\t0\t1\t1\t0\t230\t1\t1.1\t0.9;\n", kLine));
    EXPECT_NE(e.find("duplicate bus number 7"), std::string::npos) << e;
    EXPECT_NE(e.find("tiny.m:8"), std::string::npos) << e;
}

TEST(MatpowerReader, ZeroReactanceIsRefusedByTheDcModel) {
    const auto c = pg::grid::parse_matpower(
        tiny(kBuses, "\t1\t7\t0.01\t0\t0\t100\t100\t100\t0\t0\t1\t-360\t360;\n"), "tiny.m");
    try {
        pg::grid::solve_dc_power_flow(c);
        FAIL() << "x = 0 accepted";
    } catch (const pg::core::ConfigError& e) {
        EXPECT_NE(std::string(e.what()).find("tiny.m:13: branch row 1 (1-7) has x = 0"),
                  std::string::npos)
            << e.what();
    }
}

TEST(MatpowerReader, IslandWithoutReferenceIsRefused) {
    const auto c = pg::grid::parse_matpower(
        tiny(kBuses + "\t8\t1\t5\t0\t0\t0\t1\t1\t0\t230\t1\t1.1\t0.9;\n"
                      "\t9\t1\t5\t0\t0\t0\t1\t1\t0\t230\t1\t1.1\t0.9;\n",
             kLine + "\t8\t9\t0.01\t0.1\t0\t100\t100\t100\t0\t0\t1\t-360\t360;\n"),
        "tiny.m");
    try {
        pg::grid::solve_dc_power_flow(c);
        FAIL() << "island without a reference accepted";
    } catch (const pg::core::ConfigError& e) {
        EXPECT_NE(std::string(e.what()).find("island of 2 bus(es) (8, 9"), std::string::npos)
            << e.what();
    }
}

TEST(MatpowerReader, ReadsVersionOneFunctionCases) {
    PG_REQUIRE_SHARED_CASES(dir);
    const auto c = pg::grid::read_matpower(dir / "matpower" / "t_case9_opf.m");
    EXPECT_EQ(c.buses.size(), 9u);
    EXPECT_EQ(c.generators.size(), 3u);
    EXPECT_EQ(c.gencost.size(), 3u);
    EXPECT_EQ(c.gencost[0].model, 1);  // piecewise linear
    EXPECT_EQ(c.bus_index(30), 2);     // non-consecutive numbering
}

TEST(MatpowerReader, WriterRoundTripsEveryValue) {
    PG_REQUIRE_SHARED_CASES(dir);
    for (const char* name : {"case14", "case39", "case_RTS_GMLC"}) {
        const auto a = pg::grid::read_matpower(dir / "matpower" / (std::string(name) + ".m"));
        const auto b =
            pg::grid::parse_matpower(pg::grid::to_matpower(a, name, "round trip"), "copy.m");
        ASSERT_EQ(a.buses.size(), b.buses.size());
        ASSERT_EQ(a.branches.size(), b.branches.size());
        for (std::size_t i = 0; i < a.buses.size(); ++i) {
            EXPECT_EQ(a.buses[i].number, b.buses[i].number);
            EXPECT_EQ(a.buses[i].pd_mw, b.buses[i].pd_mw);
            EXPECT_EQ(a.buses[i].va_deg, b.buses[i].va_deg);
        }
        for (std::size_t l = 0; l < a.branches.size(); ++l) {
            EXPECT_EQ(a.branches[l].x_pu, b.branches[l].x_pu);
            EXPECT_EQ(a.branches[l].tap, b.branches[l].tap);
        }
        for (std::size_t g = 0; g < a.generators.size(); ++g) {
            EXPECT_EQ(a.generators[g].pg_mw, b.generators[g].pg_mw);
            EXPECT_EQ(a.generators[g].fuel, b.generators[g].fuel);
        }
    }
}

}  // namespace

// D6, D7 of the security review: values a power flow cannot hold are refused at the row,
// and a gencost count that once overflowed int (2 * n) is just a wrong count.
TEST(MatpowerReader, RefusesValuesOutsidePhysicalRangesAndHugeCostCounts) {
    std::string base = tiny(kBuses, kLine);
    std::string e = error_of(tiny(kBuses, kLine, "\t1\t1e308\t0\t99\t-99\t1\t100\t1\t100\t0;\n"));
    EXPECT_NE(e.find("Pg = 1e+308"), std::string::npos) << e;
    std::string low = base;
    low.replace(low.find("mpc.baseMVA = 100"), 17, "mpc.baseMVA = 1e-300");
    e = error_of(low);
    EXPECT_NE(e.find("baseMVA"), std::string::npos) << e;
    e = error_of(base + "mpc.gencost = [\n\t1\t0\t0\t1500000000\t0\t0\t1\t1;\n];\n");
    EXPECT_NE(e.find("n = 1500000000 needs 3000000000 values"), std::string::npos) << e;
}
