// SPDX-License-Identifier: MIT
// End-to-end tests of `packetgrid run` through the real binary.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "child_process.hpp"
#include "packetgrid/core/version.hpp"
#include "packetgrid/sim/csv_reader.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;

const fs::path kSource = packetgrid::testing::source_dir();
using packetgrid::testing::slurp;

fs::path scratch(const std::string& name) {
    const fs::path p =
        fs::temp_directory_path() / ("packetgrid-test-" + std::to_string(::getpid())) / name;
    fs::remove_all(p);
    return p;
}

int run(const std::string& args) {
    return packetgrid::testing::shell(packetgrid::testing::cli() + " " + args);
}

// A shortened fleet-tracking run (smaller fleet, 1 h burn-in, 20 min) keeps the test quick
// while crossing several 4096-device blocks and both device types.
const std::string kShort =
    " --set vpp[0].devices[0].count=5000 --set vpp[0].devices[1].count=300"
    " --set vpp[0].burn_in_h=1 --set duration_s=1200 -q";

TEST(RunCli, SameSeedGivesIdenticalOutputsWithOneAndTwoThreads) {
    const fs::path a = scratch("threads1"), b = scratch("threads2");
    const std::string scenario = (kSource / "scenarios/fleet-tracking.toml").string();
    ASSERT_EQ(run("run " + scenario + " --out " + a.string() + " --threads 1" + kShort), 0);
    ASSERT_EQ(run("run " + scenario + " --out " + b.string() + " --threads 2" + kShort), 0);
    const std::string ta = slurp(a / "timeseries.csv");
    ASSERT_GT(ta.size(), 1000u);
    EXPECT_EQ(ta, slurp(b / "timeseries.csv"));  // byte-identical
    auto ja = nlohmann::json::parse(slurp(a / "summary.json"));
    auto jb = nlohmann::json::parse(slurp(b / "summary.json"));
    for (auto* j : {&ja, &jb}) {
        j->erase("wall_s");
        j->erase("burn_in_wall_s");
    }
    EXPECT_EQ(ja, jb);
    EXPECT_EQ(ja["vpp"]["pem"]["qos_violations"], 0);
    EXPECT_TRUE(fs::exists(a / "scenario.resolved.toml"));
    // The resolved scenario reproduces the run.
    const fs::path c = scratch("resolved");
    ASSERT_EQ(
        run("run " + (a / "scenario.resolved.toml").string() + " --out " + c.string() + " -q"), 0);
    EXPECT_EQ(ta, slurp(c / "timeseries.csv"));
}

// The whole fleet-tracking scenario (about 4 s): the fleet follows its two-hour reference
// within 2 % of the reference's mean magnitude (RMSE 0.059 MW on 4.04 MW when this was
// written; 0.139 MW before the cohort cap), with no QoS violation and no saturation.
TEST(RunCli, FleetTrackingFollowsItsReferenceWithinTwoPercent) {
    const fs::path out = scratch("fleet-tracking");
    ASSERT_EQ(run("run " + (kSource / "scenarios/fleet-tracking.toml").string() + " --out " +
                  out.string() + " -q"),
              0);
    const auto ts = packetgrid::sim::read_csv_columns(out / "timeseries.csv");
    double sum_abs_ref = 0.0;
    for (double r : ts.at("vpp_pem_p_ref_mw")) sum_abs_ref += std::abs(r);
    const double mean_abs_ref = sum_abs_ref / static_cast<double>(ts.at("t_s").size());
    const auto v = nlohmann::json::parse(slurp(out / "summary.json"))["vpp"]["pem"];
    EXPECT_LE(v["tracking_rmse_mw"].get<double>(), 0.02 * mean_abs_ref);
    EXPECT_EQ(v["qos_violations"], 0);
    EXPECT_TRUE(v["first_saturation_s"].is_null());
}

// The mixed fleet (docs/pem.md, "A mixed fleet"): every kind of device reported by class,
// no QoS violation in any, every EV session that ended delivered by its departure (>= 0.99
// asked; by construction of the opt-out it is 1), the reference inside the reported limits
// and followed as fleet-tracking's is, and the split of power by class in the timeseries
// summing to the fleet's (each column printed to 1e-6 MW: four of them, 5e-6).
TEST(RunCli, FleetMixedKeepsEveryClassInItsBandAndDeliversEveryEv) {
    const fs::path out = scratch("fleet-mixed");
    ASSERT_EQ(run("run " + (kSource / "scenarios/fleet-mixed.toml").string() + " --out " +
                  out.string() + " -q"),
              0);
    const auto v = nlohmann::json::parse(slurp(out / "summary.json"))["vpp"]["mixed"];
    EXPECT_EQ(v["qos_violations"], 0);
    EXPECT_EQ(v["p_ref_outside_limits_periods"], 0);
    ASSERT_EQ(v["classes"].size(), 4u);
    for (const auto& [name, c] : v["classes"].items()) EXPECT_EQ(c["qos_violations"], 0) << name;
    const auto& ev = v["classes"]["ev_charger"];
    EXPECT_GT(ev["sessions_ended"].get<int>(), 100);  // 340 on this seed
    EXPECT_GE(ev["on_time_fraction"].get<double>(), 0.99);
    // The bar of fleet-tracking, 2 % of the mean reference magnitude (measured 0.84 %, and
    // 0.65-1.0 % on seeds 1-3).
    const auto ts = packetgrid::sim::read_csv_columns(out / "timeseries.csv");
    double sum_abs_ref = 0.0;
    for (double r : ts.at("vpp_mixed_p_ref_mw")) sum_abs_ref += std::abs(r);
    EXPECT_LE(v["tracking_rmse_mw"].get<double>(),
              0.02 * sum_abs_ref / static_cast<double>(ts.at("t_s").size()));
    const auto& total = ts.at("vpp_mixed_p_total_mw");
    for (std::size_t k = 0; k < total.size(); k += 97) {
        double sum = 0.0;
        for (const char* c : {"water_heater", "battery", "heat_pump", "ev_charger"})
            sum += ts.at(std::string("vpp_mixed_") + c + "_p_mw")[k];
        EXPECT_NEAR(sum, total[k], 5e-6) << k;
    }
}

// Finding 20 of the hostile probe: a run killed with SIGKILL renames nothing into place and
// removes nothing; the next command to write into its folder (here a power flow, which stages
// other files than a run) removes what it staged, and no one else's files.
TEST(RunCli, TheNextCommandIntoAKilledRunsFolderRemovesItsStagedFiles) {
    const fs::path out = scratch("killed");
    const std::string scenario = (kSource / "scenarios/fleet-tracking.toml").string();
    fs::create_directories(out);
    {
        // A day of simulated time: far longer than the wait for its first staged file.
        packetgrid::testing::ChildProcess killed(
            {packetgrid::testing::cli(), "run", scenario, "--out", out.string(), "--set",
             "duration_s=86400", "-q"},
            out.parent_path() / "killed.log");
        ASSERT_TRUE(packetgrid::testing::eventually([&] {
            return fs::exists(out / ".timeseries.csv.tmp");
        })) << killed.log();
    }                                                      // SIGKILL
    ASSERT_TRUE(fs::exists(out / ".timeseries.csv.tmp"));  // what the probe found
    std::ofstream(out / ".notes.tmp") << "not a run's";
    ASSERT_EQ(run("pf " + (kSource / "data/cases/synth161.m").string() + " --out " + out.string()),
              0);
    std::vector<std::string> tmp;
    for (const auto& e : fs::directory_iterator(out))
        if (e.path().filename().string().ends_with(".tmp"))
            tmp.push_back(e.path().filename().string());
    EXPECT_EQ(tmp, std::vector<std::string>{".notes.tmp"});
    EXPECT_TRUE(fs::exists(out / "bus.csv"));
}

TEST(RunCli, BadInputFailsWithoutWritingResults) {
    const fs::path bad = scratch("bad.toml");
    fs::create_directories(bad.parent_path());
    {
        std::ofstream(bad) << "name = \"x\"\n[[vpp]]\nname = \"pem\"\n[[vpp.devices]]\ntype = "
                              "\"water_heater\"\ncount = -5\n";
    }
    const fs::path out = scratch("bad-out");
    EXPECT_EQ(run("run " + bad.string() + " --out " + out.string()), 2);
    EXPECT_FALSE(fs::exists(out / "timeseries.csv"));
    EXPECT_FALSE(fs::exists(out / "summary.json"));
    EXPECT_EQ(run("run /nonexistent.toml --out " + out.string()), 1);
    EXPECT_NE(run("run"), 0);
}

// D6, D14 of the security review: values outside physical ranges are refused at the key
// (they once ran to NaN outputs and exit 0), and a scenario refused when the engine is
// built leaves no empty --out folder behind.
TEST(RunCli, ValuesOutsidePhysicalRangesAreRefusedAndLeaveNothing) {
    const std::string scenario = (kSource / "scenarios/paper-agc.toml").string();
    const fs::path out = scratch("ranges-out");
    fs::remove_all(out);
    for (const std::string set :
         {"grid.machine[0].h_s=1e-3", "event[0].delta_mw=1e8", "vpp[1].pem.mttr_s=1e-320",
          "vpp[0].power_mw=1e308", "event[0].area=nowhere"}) {
        int status = 0;
        const std::string text =
            packetgrid::testing::run_capture(packetgrid::testing::cli() + " run " + scenario +
                                                 " --out " + out.string() + " --set " + set,
                                             &status);
        EXPECT_EQ(status, 2) << set << ": " << text;
        EXPECT_NE(text.find(set.substr(0, set.find('='))), std::string::npos) << text;
        EXPECT_FALSE(fs::exists(out)) << set;
    }
}

// One --speed rule for every command: a multiple of real time in (0, 1e4], a bad value
// refused with the same message and exit status 2, never coerced.
TEST(RunCli, EveryCommandRefusesABadSpeedAlike) {
    const std::string scenario = (kSource / "scenarios/paper-agc.toml").string();
    const std::string out = scratch("speed").string();
    const std::vector<std::string> commands = {
        "run " + scenario + " --out " + out + " --speed 0", "vpp-server --speed -1",
        "emulate " + scenario + " --speed 0", "hil " + scenario + " --out " + out + " --speed 2e4"};
    for (const std::string& args : commands) {
        int status = 0;
        const std::string text =
            packetgrid::testing::run_capture(packetgrid::testing::cli() + " " + args, &status);
        EXPECT_EQ(status, 2) << args << ": " << text;
        EXPECT_NE(text.find("violates 0 < speed <= 10000"), std::string::npos)
            << args << ": " << text;
    }
    EXPECT_FALSE(fs::exists(fs::path(out) / "summary.json"));
}

TEST(RunCli, TheVersionIsTheProjects) {
    int status = 0;
    const std::string text =
        packetgrid::testing::run_capture(packetgrid::testing::cli() + " --version", &status);
    EXPECT_EQ(status, 0);
    EXPECT_EQ(text, std::string("packetgrid ") + packetgrid::core::kVersion + "\n");
}

}  // namespace
