// SPDX-License-Identifier: MIT
#pragma once
// Helpers the test suites share: the source tree and the CLI, files, subprocesses, scratch
// folders, and the shared test cases (../shared/cases, never copied into the project).

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

namespace packetgrid::testing {

/// The project's source tree.
std::filesystem::path source_dir();
/// `scenarios/<name>` of the source tree, as a string for command lines.
std::string scenario(const std::string& name);
/// The packetgrid binary of this build.
const std::string& cli();

/// A file's whole content, bytes as they are.
std::string slurp(const std::filesystem::path& file);
/// Runs `command` in a shell with its output discarded; its exit status (-1 if it did not
/// exit normally).
int shell(const std::string& command);
/// Runs `command` in a shell; its stdout and stderr, and its exit status in `status`.
std::string run_capture(const std::string& command, int* status);
/// A fresh (removed, not created) scratch path in the temp folder, unique to the process.
std::filesystem::path temp_dir(const std::string& name);

/// Where the shared test cases are: PACKETGRID_SHARED_CASES, else the first `shared/cases`
/// beside the source tree or one of its ancestors; empty if none.
std::filesystem::path shared_cases_dir();
/// Rows of a headerless numeric CSV.
std::vector<std::vector<double>> read_numeric_csv(const std::filesystem::path& file);

}  // namespace packetgrid::testing

/// Declares `dir`, the shared cases folder, or skips the test when it is absent (fails under
/// PACKETGRID_REQUIRE_CASES, which CI sets, so a missing folder never skips every check).
#define PG_REQUIRE_SHARED_CASES(dir)                                                       \
    const std::filesystem::path dir = ::packetgrid::testing::shared_cases_dir();           \
    if (dir.empty()) {                                                                     \
        if (std::getenv("PACKETGRID_REQUIRE_CASES"))                                       \
            FAIL() << "../shared/cases is required (PACKETGRID_REQUIRE_CASES) but absent"; \
        GTEST_SKIP() << "../shared/cases not found; set PACKETGRID_SHARED_CASES";          \
    }
