// SPDX-License-Identifier: MIT
#pragma once
// The networked layout's subcommands: vpp-server and emulate.

#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>
#include <vector>

struct NetArgs {
    CLI::App* server_cmd = nullptr;
    CLI::App* emulate_cmd = nullptr;
    std::string scenario, vpp;
    std::string address = "127.0.0.1";
    std::uint16_t port = 8750;
    std::string device_token, operator_token;
    double speed = 1.0;
    double duration_s = 0.0;
    int connections = 1;
    std::int64_t steps = 0;
    std::vector<std::string> overrides;
    bool quiet = false;
};

void add_net_commands(CLI::App& app, NetArgs& args);
int run_vpp_server(const NetArgs& args);
int run_emulate(const NetArgs& args);
