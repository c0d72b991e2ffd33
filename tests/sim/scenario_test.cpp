// SPDX-License-Identifier: MIT
#include "packetgrid/sim/scenario.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::sim {
namespace {

const std::string kBase = R"(name = "t"
duration_s = 60.0

[[vpp]]
name = "pem"
burn_in_h = 0.0

[vpp.pem]
packet_s = 180.0

[[vpp.devices]]
type = "water_heater"
count = 10

[[vpp.devices]]
type = "battery"
count = 5
soc_min = 0.2
)";

// Loads `text` expecting a ConfigError whose message contains each of `parts`.
void expect_refused(const std::string& text,
                    std::initializer_list<const char*> parts,
                    const std::vector<std::string>& overrides = {}) {
    try {
        parse_scenario(text, "case.toml", overrides);
        FAIL() << "accepted:\n" << text;
    } catch (const core::ConfigError& e) {
        for (const char* p : parts)
            EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
    }
}

std::string replace(std::string s, const std::string& from, const std::string& to) {
    const auto at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return s.replace(at, from.size(), to);
}

TEST(Scenario, LoadsAndResolves) {
    const Scenario sc = parse_scenario(kBase, "case.toml");
    ASSERT_EQ(sc.vpps.size(), 1u);
    EXPECT_EQ(sc.vpps[0].vpp.fleet.water_heaters[0].count, 10);
    EXPECT_EQ(sc.vpps[0].vpp.fleet.batteries[0].soc_min, 0.2);
    // The resolved file reads back to itself: every used value is in it.
    const std::string resolved = resolved_toml(sc);
    const std::string again = resolved_toml(parse_scenario(resolved, "resolved.toml"));
    // Equal but for the first (comment) line, which names the source file.
    EXPECT_EQ(again.substr(again.find('\n')), resolved.substr(resolved.find('\n')));
}

// Found by scenario_fuzz: a scenario without VPPs (a grid alone) resolves to `vpp = []`,
// which must read back as no VPPs rather than be refused as "not an array of tables".
TEST(Scenario, AScenarioWithoutVppsReadsBackFromItsResolvedText) {
    const Scenario sc = parse_scenario(
        "name = \"grid-only\"\nduration_s = 60.0\ncontroller = \"droop\"\n[grid]\ncase = "
        "\"grid.m\"\n",
        "case.toml");
    ASSERT_TRUE(sc.vpps.empty());
    const std::string resolved = resolved_toml(sc);
    ASSERT_NE(resolved.find("vpp = []"), std::string::npos) << resolved;
    EXPECT_EQ(resolved_toml(parse_scenario(resolved, "case.toml")), resolved);
}

TEST(Scenario, RefusesANegativePacketLength) {
    expect_refused(replace(kBase, "packet_s = 180.0", "packet_s = -180.0"),
                   {"case.toml:9:", "vpp[0].pem.packet_s = -180", "packet_s > 0"});
}

TEST(Scenario, RefusesAnEmptyFleet) {
    expect_refused(replace(kBase, "count = 10\n", "count = 0\n"),
                   {"case.toml:13:", "count = 0", "count > 0"});
    std::string no_devices = kBase.substr(0, kBase.find("[[vpp.devices]]"));
    expect_refused(no_devices, {"case.toml", "at least one"});
}

TEST(Scenario, RefusesABandWithMinAboveMax) {
    expect_refused(replace(kBase, "soc_min = 0.2", "soc_min = 0.9\nsoc_max = 0.4"),
                   {"case.toml:19:", "soc_max = 0.4", "soc_max > soc_min"});
}

TEST(Scenario, RefusesAnUnknownDeviceType) {
    expect_refused(
        replace(kBase, "type = \"battery\"", "type = \"solar_panel\""),
        {"case.toml:16:", "solar_panel", "water_heater, battery, heat_pump, ev_charger"});
}

TEST(Scenario, RefusesMalformedTomlWithItsPosition) {
    expect_refused(replace(kBase, "duration_s = 60.0", "duration_s = = 60"),
                   {"case.toml:2:", "malformed TOML"});
}

TEST(Scenario, RefusesUnknownKeysAndWrongTypes) {
    expect_refused(replace(kBase, "count = 10\n", "count = 10\npowr_kw = 3\n"),
                   {"case.toml:14:", "unknown key 'powr_kw'", "vpp[0].devices[0]"});
    expect_refused(replace(kBase, "count = 10\n", "count = \"ten\"\n"),
                   {"case.toml:13:", "must be an integer"});
    expect_refused(replace(kBase, "count = 10\n", "count = 10.5\n"), {"must be an integer"});
}

TEST(Scenario, RefusesAMissingFile) {
    EXPECT_THROW(load_scenario("/nonexistent/scenario.toml"), core::IoError);
}

// The hostile probe's load_scenario("/dev/zero") read without limit. A file over the
// limit (a valid scenario padded with a comment) and a file that is not a regular one are
// refused, naming the file, before anything is parsed.
TEST(Scenario, RefusesAFileOverItsLimitOrNotARegularFile) {
    const auto file = std::filesystem::temp_directory_path() /
                      ("pg-scenario-limit-" + std::to_string(::getpid()) + ".toml");
    {
        std::ofstream out(file, std::ios::binary);
        out << kBase << "# " << std::string(kMaxScenarioFileBytes, 'x') << "\n";
    }
    try {
        load_scenario(file);
        ADD_FAILURE() << "a scenario file over the limit was read";
    } catch (const core::IoError& e) {
        EXPECT_NE(std::string(e.what()).find(file.string() + ": the scenario file is over its "
                                                             "limit of 16 MiB"),
                  std::string::npos)
            << e.what();
    }
    std::filesystem::remove(file);
    // Fatal before /dev/zero: a loader without the bound would read it until memory ran out.
    ASSERT_FALSE(HasFailure());
    try {
        load_scenario("/dev/zero");
        ADD_FAILURE() << "/dev/zero was read as a scenario";
    } catch (const core::IoError& e) {
        EXPECT_STREQ(e.what(), "/dev/zero: the scenario is not a regular file");
    }
    // A FIFO with no writer: opening it to read would block for ever, so it is refused first.
    const auto fifo =
        std::filesystem::temp_directory_path() / ("pg-scenario-fifo-" + std::to_string(::getpid()));
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
    EXPECT_THROW(load_scenario(fifo), core::IoError);
    std::filesystem::remove(fifo);
}

TEST(Scenario, AppliesOverridesAsIfWrittenInTheFile) {
    const Scenario sc = parse_scenario(
        kBase, "case.toml",
        {"vpp[0].devices[0].count=25", "vpp.0.coordinator.rule=threshold", "seed=99"});
    EXPECT_EQ(sc.vpps[0].vpp.fleet.water_heaters[0].count, 25);
    EXPECT_EQ(sc.vpps[0].vpp.coordinator.rule, pem::CoordinatorRule::kThreshold);
    EXPECT_EQ(sc.seed, 99u);
    expect_refused(kBase, {"unknown key 'cout'"}, {"vpp[0].devices[0].cout=25"});
    expect_refused(kBase, {"--set vpp[0].pem.packet_s=-1", "packet_s > 0"},
                   {"vpp[0].pem.packet_s=-1"});
    expect_refused(kBase, {"index 3 is past the end"}, {"vpp[3].name=x"});
    expect_refused(kBase, {"rule = 'fastest'", "one of threshold"},
                   {"vpp[0].coordinator.rule=fastest"});
}

}  // namespace
}  // namespace packetgrid::sim

namespace packetgrid::sim {
namespace {

// Bad MPC inputs are refused before the run, naming the key and the rule.
TEST(ScenarioMpc, RefusesBadMpcInputsBeforeTheRun) {
    const std::string file = PACKETGRID_SOURCE_DIR "/scenarios/paper-mpc.toml";
    const auto sc = load_scenario(file);
    EXPECT_EQ(sc.controller, Controller::kMpc);
    EXPECT_EQ(sc.mpc.options.horizon_steps, 25);
    for (const auto& [set, key] : std::vector<std::pair<std::string, std::string>>{
             {"mpc.horizon_steps=0", "horizon_steps"},
             {"vpp[0].ramp_mw_per_s=-1", "ramp_mw_per_s"},
             {"vpp[0].soc_min=-0.2", "soc_min"},
             {"vpp[0].eta_dis=1.1", "eta_dis"},
             {"mpc.backend='clp'", "backend"},
             {"mpc.fleet_limit_fraction=0", "fleet_limit_fraction"}}) {
        try {
            load_scenario(file, {set});
            ADD_FAILURE() << "accepted " << set;
        } catch (const core::ConfigError& e) {
            EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
        }
    }
    // What the run used is written back and reads the same.
    const auto again = parse_scenario(resolved_toml(sc), "resolved");
    EXPECT_EQ(again.mpc.options.horizon_steps, 25);
    EXPECT_EQ(again.mpc.options.backend, control::QpBackend::kInteriorPoint);
}

}  // namespace
}  // namespace packetgrid::sim
