// SPDX-License-Identifier: MIT
// The operator's live commands as the engine applies them, on a run of paper-mpc.

#include <gtest/gtest.h>

#include <filesystem>
#include <map>

#include "packetgrid/sim/csv_reader.hpp"
#include "packetgrid/sim/engine.hpp"
#include "packetgrid/sim/operator_command.hpp"
#include "test_support.hpp"

namespace packetgrid::sim {
namespace {

namespace fs = std::filesystem;

TEST(OperatorCommand, SwitchesControllersStepsTheLoadAndRefusesWhatItCannotDo) {
    const fs::path out_path = testing::temp_dir("pg-operator");
    const Scenario sc = load_scenario(testing::scenario("paper-mpc.toml"),
                                      {"duration_s=900", "vpp[1].devices[0].count=500",
                                       "vpp[1].devices[1].count=50", "vpp[1].burn_in_h=1"});
    // The commands, by the time they arrive.
    const std::multimap<double, std::string> script = {
        {300.0, R"({"command":"controller","controller":"agc"})"},
        {400.0, R"({"command":"load_step","area":"int","delta_mw":-20})"},
        {450.0, R"({"command":"agc_gain","area":"nowhere","ki_per_s":0.1})"},
        {600.0, R"({"command":"mpc","horizon_steps":10})"},
        {600.0, R"({"command":"controller","controller":"mpc"})"},
    };
    double now_s = 0.0;
    RunOptions o;
    o.progress = false;
    o.before_grid_step = [&](std::int64_t, double t_s) { now_s = t_s; };
    auto next = script.begin();
    o.poll_commands = [&] {
        std::vector<RunOptions::ReceivedCommand> due;
        for (; next != script.end() && next->first <= now_s; ++next) {
            RunOptions::ReceivedCommand c;
            c.text = next->second;
            std::string why;
            EXPECT_TRUE(parse_operator_command(c.text, &c.command, &why)) << why;
            due.push_back(c);
        }
        return due;
    };
    OutputDir out(out_path);
    const RunResult r = run_scenario(sc, out, o);
    out.commit();
    // Solves at 0, 60, ..., 240 s; none under AGC (300 to 600 s); again from 600 s: 600 ...
    // 840 s. Ten in all.
    EXPECT_EQ(r.summary["mpc"]["solves"].get<int>(), 10);
    int applied = 0, refused = 0;
    for (const auto& e : r.summary["events"]) {
        if (e["kind"] != "operator") continue;
        e["applied"].get<bool>() ? ++applied : ++refused;
        if (!e["applied"].get<bool>()) {
            EXPECT_NE(e["why"].get<std::string>().find("nowhere"), std::string::npos);
        }
    }
    EXPECT_EQ(applied, 4);
    EXPECT_EQ(refused, 1);
    EXPECT_EQ(r.summary["operator_commands"].get<int>(), 5);
    // The load drops by the command's 20 MW at 400 s. Rows are 2 s apart and load_mw also
    // moves with frequency (load damping D = 1: 560 MW x |df| / 60 Hz, under 0.5 MW for
    // the |df| < 0.05 Hz of this run).
    const auto ts = read_csv_columns(out_path / "timeseries.csv");
    double at_398 = 0.0, at_402 = 0.0;
    for (std::size_t i = 0; i < ts.at("t_s").size(); ++i) {
        if (std::abs(ts.at("t_s")[i] - 398.0) < 1e-9) at_398 = ts.at("load_mw")[i];
        if (std::abs(ts.at("t_s")[i] - 402.0) < 1e-9) at_402 = ts.at("load_mw")[i];
    }
    EXPECT_NEAR(at_402 - at_398, -20.0, 0.5);
    fs::remove_all(out_path);
}

}  // namespace
}  // namespace packetgrid::sim
