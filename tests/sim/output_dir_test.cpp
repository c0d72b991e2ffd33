// SPDX-License-Identifier: MIT
// OutputDir: all or nothing. Staged files appear only on commit; a failure removes them and
// any folder the run created; JSON with a number that is not finite is refused.
#include "packetgrid/sim/output_dir.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "packetgrid/core/errors.hpp"
#include "test_support.hpp"

namespace packetgrid::sim {
namespace {

namespace fs = std::filesystem;

TEST(OutputDir, AFailedRunLeavesNoFolderItCreated) {
    const fs::path root = testing::temp_dir("pg-outdir");
    {
        OutputDir out(root / "a" / "b");
        out.write_text("x.txt", "half");
        EXPECT_TRUE(fs::exists(root / "a" / "b"));
    }  // no commit: as if an exception had left the run
    EXPECT_FALSE(fs::exists(root));
}

TEST(OutputDir, AFolderThatWasThereAndItsFilesStay) {
    const fs::path root = testing::temp_dir("pg-outdir-kept");
    fs::create_directories(root);
    {
        OutputDir out(root);
        out.write_text("x.txt", "first");
        out.commit();
    }
    {
        OutputDir out(root);
        out.write_text("x.txt", "second, never committed");
    }
    EXPECT_EQ(testing::slurp(root / "x.txt"), "first");
    EXPECT_FALSE(fs::exists(root / ".x.txt.tmp"));
    fs::remove_all(root);
}

// Finding 20: what a run killed with SIGKILL staged is the next run's to remove; a run still
// writing into the folder holds it, so its staged files are never taken for strays.
TEST(OutputDir, TheNextRunRemovesAKilledRunsStagedFilesAndNoOneElses) {
    const fs::path root = testing::temp_dir("pg-outdir-strays");
    fs::create_directories(root);
    for (const char* name :
         {".timeseries.csv.tmp", ".summary.json.tmp", ".scenario.resolved.toml.tmp",
          ".paper_panels.png.tmp", ".notes.tmp", "timeseries.csv.tmp"})
        std::ofstream(root / name) << "left";
    {
        OutputDir out(root);
        for (const char* gone : {".timeseries.csv.tmp", ".summary.json.tmp",
                                 ".scenario.resolved.toml.tmp", ".paper_panels.png.tmp"})
            EXPECT_FALSE(fs::exists(root / gone)) << gone;
        EXPECT_TRUE(fs::exists(root / ".notes.tmp"));          // not a name a run stages
        EXPECT_TRUE(fs::exists(root / "timeseries.csv.tmp"));  // nor this
        out.write_text("x.csv", "staged");
        try {
            OutputDir second(root);
            ADD_FAILURE() << "two runs write into one folder";
        } catch (const core::IoError& e) {
            EXPECT_NE(std::string(e.what()).find("another run is writing"), std::string::npos)
                << e.what();
        }
        EXPECT_TRUE(fs::exists(root / ".x.csv.tmp"));  // the refused run removed nothing
        out.commit();
    }
    EXPECT_EQ(testing::slurp(root / "x.csv"), "staged");
    OutputDir again(root);  // released with its run
    fs::remove_all(root);
}

TEST(OutputDir, JsonWithANonFiniteNumberIsRefusedNamingTheKey) {
    const fs::path root = testing::temp_dir("pg-outdir-json");
    OutputDir out(root);
    nlohmann::ordered_json j;
    j["vpp"]["pem"]["soc_min"] = 0.25;
    j["vpp"]["pem"]["rmse"] = std::nan("");
    try {
        out.write_json("summary.json", j);
        ADD_FAILURE() << "NaN was written";
    } catch (const core::SolverError& e) {
        EXPECT_NE(std::string(e.what()).find("summary.json: vpp.pem.rmse"), std::string::npos)
            << e.what();
    }
    j["vpp"]["pem"]["rmse"] = 0.5;
    out.write_json("summary.json", j);
    out.commit();
    EXPECT_EQ(nlohmann::json::parse(testing::slurp(root / "summary.json"))["vpp"]["pem"]["rmse"],
              0.5);
    fs::remove_all(root);
}

}  // namespace
}  // namespace packetgrid::sim
