// SPDX-License-Identifier: MIT
#pragma once

// Where the public test cases and MATPOWER's results live (../shared/cases, never copied
// into the project). Tests skip with a message when they are absent; CI sets
// PACKETGRID_REQUIRE_CASES=1 so that a missing folder fails instead of skipping everything.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace packetgrid::testing {

inline std::filesystem::path shared_cases_dir() {
    if (const char* env = std::getenv("PACKETGRID_SHARED_CASES")) return env;
    for (const char* candidate : {PACKETGRID_SOURCE_DIR "/../shared/cases", "/work/shared/cases"})
        if (std::filesystem::exists(std::filesystem::path(candidate) / "matpower"))
            return candidate;
    return {};
}

/// Rows of a headerless numeric CSV.
inline std::vector<std::vector<double>> read_numeric_csv(const std::filesystem::path& file) {
    std::ifstream in(file);
    std::vector<std::vector<double>> rows;
    for (std::string line; std::getline(in, line);) {
        if (line.empty()) continue;
        std::vector<double> row;
        std::stringstream ss(line);
        for (std::string cell; std::getline(ss, cell, ',');) row.push_back(std::stod(cell));
        rows.push_back(std::move(row));
    }
    return rows;
}

}  // namespace packetgrid::testing

#define PG_REQUIRE_SHARED_CASES(dir)                                                       \
    const std::filesystem::path dir = ::packetgrid::testing::shared_cases_dir();           \
    if (dir.empty()) {                                                                     \
        if (std::getenv("PACKETGRID_REQUIRE_CASES"))                                       \
            FAIL() << "../shared/cases is required (PACKETGRID_REQUIRE_CASES) but absent"; \
        GTEST_SKIP() << "../shared/cases not found; set PACKETGRID_SHARED_CASES";          \
    }
