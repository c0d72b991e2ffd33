// SPDX-License-Identifier: MIT
#pragma once
// `packetgrid tds`: a transient-stability run of a PSS/E (or MATPOWER) case with DYR data.

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

struct TdsArgs {
    CLI::App* cmd = nullptr;
    std::string case_file, dyr_file, out;
    double tf_s = 10.0;
    double step_s = 1.0 / 120.0;
    std::vector<std::string> trip_branch, fault_bus, trip_gen, load_step;
    std::string loads = "z";
    int newton_iterations = 25;
    double newton_tolerance = 1e-8;
    bool skip_unsupported = false;
    bool quiet = false;
};

void add_tds_command(CLI::App& app, TdsArgs& a);
int run_tds(const TdsArgs& a);
