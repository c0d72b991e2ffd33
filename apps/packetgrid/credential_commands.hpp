// SPDX-License-Identifier: MIT
#pragma once
// `packetgrid devices add|revoke|list` and `packetgrid operators add|revoke|list`.

#include <CLI/CLI.hpp>
#include <string>

struct CredentialArgs {
    CLI::App *devices_cmd = nullptr, *devices_add = nullptr, *devices_revoke = nullptr,
             *devices_list = nullptr;
    CLI::App *operators_cmd = nullptr, *operators_add = nullptr, *operators_revoke = nullptr,
             *operators_list = nullptr;
    std::string db, vpp = "pem", ids, tokens_out, name, role;
    // devices add: what the devices are enrolled as (all three, or none)
    std::string kind;
    double rating_kw = 0.0, capacity_kwh = -1.0;
};
void add_credential_commands(CLI::App& app, CredentialArgs& args);
bool credential_command_chosen(const CredentialArgs& args);
int run_credential_command(const CredentialArgs& args);
