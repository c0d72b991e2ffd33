// SPDX-License-Identifier: MIT
// OutputDir: all or nothing. Staged files appear only on commit; a failure removes them and
// any folder the run created; JSON with a number that is not finite is refused.
#include "packetgrid/sim/output_dir.hpp"

#include <gtest/gtest.h>

#include <cmath>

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
