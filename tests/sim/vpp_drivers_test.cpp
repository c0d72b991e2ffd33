// SPDX-License-Identifier: MIT
// A VPP's reference has one writer at a time, chosen by the engine (docs/architecture.md,
// "Who drives a VPP"): the MPC while it controls the VPP's area, even when another area's AGC
// names the VPP as a participant; the AGC once an operator hands the area back to it; and the
// VPP's timeseries reference shows the writer: steps only at MPC samples under the MPC, at AGC
// cycles under the AGC.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "packetgrid/sim/csv_reader.hpp"
#include "packetgrid/sim/engine.hpp"
#include "packetgrid/sim/operator_command.hpp"
#include "test_support.hpp"

namespace packetgrid::sim {
namespace {

namespace fs = std::filesystem;

// The instants (s, at the rows' 2 s resolution) where the reference of `vpp` changed.
std::set<double> changes(const std::map<std::string, std::vector<double>>& ts,
                         const std::string& vpp,
                         double from_s,
                         double to_s) {
    const auto& t = ts.at("t_s");
    const auto& p = ts.at("vpp_" + vpp + "_p_ref_mw");
    std::set<double> out;
    for (std::size_t i = 1; i < t.size(); ++i)
        if (t[i] > from_s && t[i] <= to_s && p[i] != p[i - 1]) out.insert(t[i]);
    return out;
}

TEST(VppDrivers, TheMpcAloneDrivesItsVppsUntilTheAgcTakesTheAreaBack) {
    const fs::path out_path = testing::temp_dir("pg-drivers");
    // paper-mpc, with the external area's AGC naming the PEM VPP (which lies in the MPC's
    // area) beside its machine.
    const std::string file = testing::scenario("paper-mpc.toml");
    std::string text = testing::slurp(file);
    const std::string ext = "unit = \"ext\"\n";
    ASSERT_NE(text.find(ext), std::string::npos);
    text.insert(text.find(ext) + ext.size(), "\n[[agc.area.participant]]\nunit = \"pem\"\n");
    const Scenario sc = parse_scenario(text, file,
                                       {"duration_s=600", "vpp[1].devices[0].count=500",
                                        "vpp[1].devices[1].count=50", "vpp[1].burn_in_h=1"});
    double now_s = 0.0;
    bool handed_back = false;
    RunOptions o;
    o.progress = false;
    o.before_grid_step = [&](std::int64_t, double t_s) { now_s = t_s; };
    o.poll_commands = [&] {
        std::vector<RunOptions::ReceivedCommand> due;
        if (handed_back || now_s < 300.0) return due;
        handed_back = true;
        RunOptions::ReceivedCommand c;
        c.text = R"({"command":"controller","controller":"agc"})";
        std::string why;
        EXPECT_TRUE(parse_operator_command(c.text, &c.command, &why)) << why;
        due.push_back(c);
        return due;
    };
    OutputDir out(out_path);
    run_scenario(sc, out, o);
    out.commit();
    const auto ts = read_csv_columns(out_path / "timeseries.csv");
    // Under the MPC (to 300 s) the reference moves at its samples alone, every 60 s (a row
    // at t reports the period that ends at t: a plan applied at 60 s shows from 62 s on).
    for (const double t : changes(ts, "pem", 4.0, 300.0))
        EXPECT_EQ(std::fmod(t - 2.0, 60.0), 0.0) << "the reference moved at " << t << " s";
    // Under the AGC the external area's AGC drives it: it moves between the samples too.
    std::size_t between = 0;
    for (const double t : changes(ts, "pem", 304.0, 600.0))
        between += std::fmod(t - 2.0, 60.0) != 0.0;
    EXPECT_GT(between, 5u);
    fs::remove_all(out_path);
}

}  // namespace
}  // namespace packetgrid::sim
