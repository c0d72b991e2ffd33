// SPDX-License-Identifier: MIT
// `packetgrid case synth` through the real binary: the synthetic 161-bus case the scenarios
// use (data/cases/synth161.m) is what the generator writes, byte for byte, so the file in
// the tree is never edited by hand away from its generator, nor the generator changed
// without it.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
using packetgrid::testing::cli;
using packetgrid::testing::run_capture;
using packetgrid::testing::slurp;

// The case's MATPOWER function is named after the file, so the copy is named as in the tree.
TEST(CaseSynthCli, WritesDataCasesSynth161ByteForByte) {
    const fs::path dir = packetgrid::testing::temp_dir("pg-case-synth");
    fs::create_directories(dir);
    int status = -1;
    const std::string said =
        run_capture(cli() + " case synth --out " + (dir / "synth161.m").string(), &status);
    ASSERT_EQ(status, 0) << said;
    const std::string expected = slurp(packetgrid::testing::source_dir() / "data/cases/synth161.m");
    ASSERT_FALSE(expected.empty());
    EXPECT_TRUE(slurp(dir / "synth161.m") == expected)
        << "data/cases/synth161.m is not what `packetgrid case synth` writes";
    EXPECT_NE(said.find("written to " + (dir / "synth161.m").string()), std::string::npos) << said;
    EXPECT_FALSE(fs::exists(dir / "synth161.m.tmp"));
    fs::remove_all(dir);
}

// The seed is the generator's: another one gives another system, and says so in the file.
TEST(CaseSynthCli, AnotherSeedGivesAnotherCase) {
    const fs::path dir = packetgrid::testing::temp_dir("pg-case-synth-seed");
    fs::create_directories(dir);
    int status = -1;
    run_capture(cli() + " case synth --seed 5 --out " + (dir / "synth161.m").string(), &status);
    ASSERT_EQ(status, 0);
    const std::string text = slurp(dir / "synth161.m");
    EXPECT_NE(text.find("packetgrid case synth --seed 5"), std::string::npos);
    EXPECT_FALSE(text == slurp(packetgrid::testing::source_dir() / "data/cases/synth161.m"));
    fs::remove_all(dir);
}

// A folder that is not there: an error naming the file, and nothing written.
TEST(CaseSynthCli, AnOutputThatCannotBeWrittenIsAnErrorAndLeavesNothing) {
    const fs::path dir = packetgrid::testing::temp_dir("pg-case-synth-missing");
    int status = 0;
    const std::string said =
        run_capture(cli() + " case synth --out " + (dir / "synth161.m").string(), &status);
    EXPECT_NE(status, 0) << said;
    EXPECT_NE(said.find((dir / "synth161.m").string()), std::string::npos) << said;
    EXPECT_FALSE(fs::exists(dir));
}

}  // namespace
