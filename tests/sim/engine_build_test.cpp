// SPDX-License-Identifier: MIT
// sim::Engine checks every reference between the parts of a scenario when it is built,
// before any burn-in or step: an event, an AGC participant, a VPP bus, the MPC's area or
// costs that name what the case does not have are refused at the key, file:line:col.
#include <gtest/gtest.h>

#include <fstream>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/sim/engine.hpp"
#include "test_support.hpp"

namespace packetgrid::sim {
namespace {

namespace fs = std::filesystem;

// paper-agc's text with `from` replaced by `to`, its case path made absolute, written to a
// scratch file so that positions in messages are lines of that file.
fs::path variant(const std::string& base, const std::string& from, const std::string& to) {
    std::string text = testing::slurp(testing::source_dir() / "scenarios" / base);
    const std::string case_line = "case = \"../data/cases/synth161.m\"";
    text.replace(text.find(case_line), case_line.size(),
                 "case = \"" + (testing::source_dir() / "data/cases/synth161.m").string() + "\"");
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text.replace(at, from.size(), to);
    const fs::path dir = testing::temp_dir("pg-engine-build");
    fs::create_directories(dir);
    const fs::path file = dir / base;
    std::ofstream(file) << text;
    return file;
}

// The line of `needle` in the file.
int line_of(const fs::path& file, const std::string& needle) {
    std::ifstream in(file);
    int n = 0;
    for (std::string line; std::getline(in, line);) {
        ++n;
        if (line.find(needle) != std::string::npos) return n;
    }
    return 0;
}

// Builds an engine (no run) expecting a refusal of `key` at the line of `needle`.
void expect_refused(const fs::path& file,
                    const std::string& needle,
                    const std::string& key,
                    const std::string& rule) {
    const Scenario sc = load_scenario(file);
    RunOptions o;
    o.progress = false;
    o.threads = 1;
    try {
        Engine e(sc, o);
        ADD_FAILURE() << "accepted " << needle;
    } catch (const core::ConfigError& e) {
        ASSERT_TRUE(e.refusal().has_value()) << e.what();
        const core::Refusal& r = *e.refusal();
        EXPECT_EQ(r.path.empty() ? r.key : r.path + "." + r.key, key) << e.what();
        EXPECT_EQ(r.file, file.string());
        EXPECT_EQ(r.line, line_of(file, needle)) << e.what();
        EXPECT_NE(r.rule.find(rule), std::string::npos) << e.what();
    }
}

TEST(EngineBuild, RefusesEventTargetsTheCaseDoesNotHave) {
    expect_refused(
        variant("paper-agc.toml", "area = \"int\"\ndelta_mw", "area = \"north\"\ndelta_mw"),
        "area = \"north\"", "event[0].area", "an area of the grid");
    expect_refused(variant("paper-agc.toml", "kind = \"load_step\"\narea = \"int\"",
                           "kind = \"machine_trip\"\nunit = \"g9\""),
                   "unit = \"g9\"", "event[0].unit", "a machine of the grid");
    expect_refused(variant("paper-agc.toml", "kind = \"load_step\"\narea = \"int\"",
                           "kind = \"branch_trip\"\nbranch = 9999"),
                   "branch = 9999", "event[0].branch", "a branch row of the case");
    expect_refused(variant("paper-agc.toml", "area = \"int\"\ndelta_mw", "buses = [999]\ndelta_mw"),
                   "buses = [999]", "event[0].buses", "bus numbers of the case");
}

TEST(EngineBuild, RefusesAgcAreasAndParticipantsThatAreNotThere) {
    expect_refused(variant("paper-agc.toml", "unit = \"g2\"", "unit = \"g7\""), "unit = \"g7\"",
                   "agc.area[0].participant[2].unit", "a machine of the grid or a VPP");
    expect_refused(
        variant("paper-agc.toml", "[[agc.area]]\nname = \"int\"", "[[agc.area]]\nname = \"inner\""),
        "name = \"inner\"", "agc.area[0].name", "an area of the grid");
}

TEST(EngineBuild, RefusesVppBusesAndMachinesTheCaseDoesNotHave) {
    expect_refused(variant("paper-agc.toml", "buses = [124]", "buses = [9124]"), "buses = [9124]",
                   "vpp[0].buses", "bus numbers of the case");
    expect_refused(variant("paper-agc.toml", "name = \"ext\"\nh_s", "name = \"far\"\nh_s"),
                   "name = \"far\"", "grid.machine[0].name", "a machine of the case");
}

TEST(EngineBuild, RefusesAnMpcAreaOrCostThatIsNotThere) {
    expect_refused(variant("paper-mpc.toml", "[mpc]\narea = \"int\"", "[mpc]\narea = \"south\""),
                   "area = \"south\"", "mpc.area", "an area of the grid");
    expect_refused(variant("paper-mpc.toml", "backend = \"ipm\"",
                           "backend = \"ipm\"\n[mpc.deviation_cost]\ng5 = 0.1"),
                   "g5 = 0.1", "mpc.deviation_cost.g5", "a machine the MPC dispatches");
}

TEST(EngineBuild, TheShippedScenariosBuild) {
    for (const char* name : {"paper-agc.toml", "paper-mpc.toml", "fleet-tracking.toml"}) {
        RunOptions o;
        o.progress = false;
        o.threads = 1;
        EXPECT_NO_THROW(Engine(load_scenario(testing::scenario(name)), o)) << name;
    }
}

}  // namespace
}  // namespace packetgrid::sim
