// SPDX-License-Identifier: MIT
// `packetgrid tds` end to end: its files, and its exits on bad input with nothing written.

#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "packetgrid/sim/csv_reader.hpp"
#include "test_support.hpp"

namespace pg = packetgrid;
namespace fs = std::filesystem;
using pg::testing::cli;
using pg::testing::run_capture;

TEST(TdsCli, KundurWritesTheTimeseriesSummaryAndFigure) {
    PG_REQUIRE_SHARED_CASES(cases);
    const fs::path out = pg::testing::temp_dir("tds_kundur");
    int status = -1;
    const std::string log = run_capture(cli() + " tds " + (cases / "andes/kundur.raw").string() +
                                            " " + (cases / "andes/kundur_full.dyr").string() +
                                            " --tf 5 --step 0.0333333333333333 " +
                                            "--fault-bus 3,3.1,8,0,0.05 --out " + out.string(),
                                        &status);
    ASSERT_EQ(status, 0) << log;
    const auto cols = pg::sim::read_csv_columns(out / "timeseries.csv");
    for (const char* c : {"t_s", "gen_1_1_delta_deg", "gen_1_1_omega_pu", "gen_1_1_pe_mw",
                          "gen_1_1_pm_mw", "gen_1_1_efd_pu", "bus_8_vm_pu", "bus_8_va_deg"})
        EXPECT_TRUE(cols.count(c)) << c;
    // The Toggle at 2 s and the fault's two events each add a row at their time.
    EXPECT_EQ(cols.at("t_s").size(), 151u + 3u);
    const auto s = nlohmann::json::parse(pg::testing::slurp(out / "summary.json"));
    // 150 steps of 1/30 s: the event at 3.1 s ends a shortened step, and the grid after it
    // runs from 3.1 s, so the count stays.
    EXPECT_EQ(s["solver"]["steps"].get<int>(), 150);
    EXPECT_GT(s["solver"]["newton_iterations"].get<int>(), 150);
    EXPECT_EQ(s["events"].size(), 3u);
    EXPECT_EQ(s["machines"].get<int>(), 4);
    EXPECT_TRUE(fs::exists(out / "tds.png") || !pg::testing::shell("command -v gnuplot"));
    fs::remove_all(out);
}

// A MATPOWER case with a DYR file: its machines are "1" at each bus, its branches numbered
// as ANDES numbers them, so kundur_full.dyr's records and its Toggle bind to case11kundur.
TEST(TdsCli, AMatpowerCaseTakesADyrFile) {
    PG_REQUIRE_SHARED_CASES(cases);
    const fs::path out = pg::testing::temp_dir("tds_matpower");
    int status = -1;
    const std::string log = run_capture(
        cli() + " tds " + (cases / "matpower/case11kundur.m").string() + " " +
            (cases / "andes/kundur_full.dyr").string() + " --tf 3 -q --out " + out.string(),
        &status);
    ASSERT_EQ(status, 0) << log;
    const auto s = nlohmann::json::parse(pg::testing::slurp(out / "summary.json"));
    EXPECT_EQ(s["machines"].get<int>(), 4);
    EXPECT_EQ(s["events"].size(), 1u);
    fs::remove_all(out);
}

TEST(TdsCli, BadInputExitsNonZeroAndWritesNothing) {
    PG_REQUIRE_SHARED_CASES(cases);
    const fs::path out = pg::testing::temp_dir("tds_bad");
    const std::string three = (cases / "dynamics/psse_tgov1/ThreeBusMulti.raw").string();
    const std::string dyr = (cases / "dynamics/psse_tgov1/ThreeBus_TGOV1.dyr").string();
    struct Case {
        std::string args, message;
        int status;
    };
    const Case bad[] = {
        {(cases / "andes/ieee14.raw").string() + " " + (cases / "andes/ieee14.dyr").string(),
         "model ST2CUT is not supported", 2},
        {three + " " + dyr + " --trip-branch 1,101,109,1", "no branch 101-109 circuit '1'", 2},
        {three + " " + dyr + " --fault-bus 2,1,103,0,0.01", "T_OFF must come after T_ON", 2},
        {three + " " + dyr + " --load-step 3,103,10", "events must fall inside the run", 2},
        {three + " " + dyr + " --step 0", "step_s = 0 violates", 2},
        {three + " " + dyr + " --fault-bus 0.5,1,103,0,0.0001 --newton-iterations 2",
         "Newton's method did not converge at t = 0.5", 1},
        {three + " missing.dyr", "cannot read DYR file missing.dyr", 1},
    };
    for (const Case& b : bad) {
        SCOPED_TRACE(b.args);
        int status = -1;
        const std::string log =
            run_capture(cli() + " tds " + b.args + " --tf 2 -q --out " + out.string(), &status);
        EXPECT_EQ(status, b.status) << log;
        EXPECT_NE(log.find(b.message), std::string::npos) << log;
        EXPECT_FALSE(fs::exists(out / "timeseries.csv"));
        EXPECT_FALSE(fs::exists(out / "summary.json"));
    }
    fs::remove_all(out);
}

// Finding 19 of the hostile probe: a bus number of an event flag was converted to int
// unchecked (undefined for 1e300, UBSan), and 101.5 silently read as bus 101. Each is now a
// refusal naming the flag and the field.
TEST(TdsCli, AnEventFlagsBusNumberMustBeAWholeNumberInRange) {
    PG_REQUIRE_SHARED_CASES(cases);
    const fs::path out = pg::testing::temp_dir("tds_bus_numbers");
    const std::string three = (cases / "dynamics/psse_tgov1/ThreeBusMulti.raw").string() + " " +
                              (cases / "dynamics/psse_tgov1/ThreeBus_TGOV1.dyr").string();
    const std::pair<std::string, std::string> bad[] = {
        {"--trip-branch 1,1e300,102,1", "--trip-branch 1,1e300,102,1: FROM = '1e300' must be"},
        {"--trip-branch 1,101,-1e300,1", "TO = '-1e300' must be a whole bus number"},
        {"--trip-branch 1,101.5,102,1", "FROM = '101.5' must be a whole bus number"},
        {"--trip-gen 1,1e10,1", "--trip-gen 1,1e10,1: BUS = '1e10' must be a whole bus number"},
        {"--fault-bus 1,1.1,1e300,0,0.01", "BUS = '1e300' must be a whole bus number"},
        {"--load-step 1,-3e9,10", "--load-step 1,-3e9,10: BUS = '-3e9' must be"},
        {"--load-step 1,0,10", "BUS = '0' must be a whole bus number"},
    };
    for (const auto& [flag, message] : bad) {
        SCOPED_TRACE(flag);
        int status = -1;
        const std::string log = run_capture(
            cli() + " tds " + three + " " + flag + " --tf 2 -q --out " + out.string(), &status);
        EXPECT_EQ(status, 2) << log;
        EXPECT_NE(log.find(message), std::string::npos) << log;
        EXPECT_FALSE(fs::exists(out / "timeseries.csv"));
    }
    fs::remove_all(out);
}
