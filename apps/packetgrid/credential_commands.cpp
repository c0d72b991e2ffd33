// SPDX-License-Identifier: MIT
// `packetgrid devices` and `packetgrid operators`: the credential file a VPP server reads
// (`vpp-server --db`), docs/security.md.
#include "credential_commands.hpp"

#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <optional>
#include <string>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/credentials.hpp"

namespace pg = packetgrid;

namespace {

// "5" or "0-99": an inclusive range of device ids.
std::pair<std::uint32_t, std::uint32_t> id_range(const std::string& text) {
    const auto dash = text.find('-');
    try {
        std::size_t used = 0;
        const unsigned long first = std::stoul(text.substr(0, dash), &used);
        if (used != (dash == std::string::npos ? text.size() : dash))
            throw std::invalid_argument("");
        unsigned long last = first;
        if (dash != std::string::npos) {
            last = std::stoul(text.substr(dash + 1), &used);
            if (used != text.size() - dash - 1) throw std::invalid_argument("");
        }
        if (last < first || last > 0xFFFFFFFFul || last - first >= 100'000'000ul)
            throw std::invalid_argument("");
        return {static_cast<std::uint32_t>(first), static_cast<std::uint32_t>(last)};
    } catch (const std::exception&) {
        throw pg::core::ConfigError(fmt::format(
            "--ids '{}' must be a device id or a range first-last (at most 10^8 ids)", text));
    }
}

pg::net::Role role_named(const std::string& name) {
    pg::net::Role r = pg::net::Role::kViewer;
    if (!pg::core::parse_enum<pg::net::Role>(pg::net::kRoleNames, name, &r))
        throw pg::core::ConfigError(
            fmt::format("--role '{}' must be one of {}", name,
                        pg::core::enum_choices<pg::net::Role>(pg::net::kRoleNames)));
    return r;
}

// `devices add --kind K --rating-kw R --capacity-kwh C`: what the devices are enrolled as,
// which their hellos may not exceed; none if no --kind is given.
std::optional<pg::net::DeviceEnrollment> enrollment_of(const CredentialArgs& a) {
    if (a.kind.empty()) {
        if (a.rating_kw != 0.0 || a.capacity_kwh >= 0.0)
            throw pg::core::ConfigError("--rating-kw and --capacity-kwh need --kind");
        return std::nullopt;
    }
    pg::net::DeviceEnrollment e;
    bool known = false;
    std::string kinds;
    for (int k = 0; k < pg::net::kDeviceKindCount; ++k) {
        const auto kind = static_cast<pg::net::DeviceKind>(k);
        kinds += fmt::format("{}{}", k ? ", " : "", pg::net::to_string(kind));
        if (a.kind == pg::net::to_string(kind)) e.kind = kind, known = true;
    }
    if (!known)
        throw pg::core::ConfigError(fmt::format("--kind '{}' is not one of {}", a.kind, kinds));
    // The protocol's own bounds on a hello (docs/protocol.md).
    if (!(a.rating_kw >= pg::net::kMinRatingKw && a.rating_kw <= pg::net::kMaxRatingKw))
        throw pg::core::ConfigError(
            fmt::format("--rating-kw {} must be in [0.001, 10000] (with --kind)", a.rating_kw));
    if (!(a.capacity_kwh >= 0.0 && a.capacity_kwh * 3.6e6 <= pg::net::kMaxEnergyCapJ))
        throw pg::core::ConfigError(
            fmt::format("--capacity-kwh {} must be in [0, {}] (with --kind)", a.capacity_kwh,
                        pg::net::kMaxEnergyCapJ / 3.6e6));
    e.rating_kw = a.rating_kw;
    e.e_cap_j = a.capacity_kwh * 3.6e6;
    return e;
}

}  // namespace

void add_credential_commands(CLI::App& app, CredentialArgs& a) {
    a.devices_cmd = app.add_subcommand("devices", "Manage device credentials (vpp-server --db)");
    a.devices_cmd->require_subcommand(1);
    auto* add = a.devices_add = a.devices_cmd->add_subcommand(
        "add", "New credentials for devices (replacing theirs: rotation); prints id and token");
    auto* revoke = a.devices_revoke =
        a.devices_cmd->add_subcommand("revoke", "Revoke devices' credentials");
    auto* list = a.devices_list = a.devices_cmd->add_subcommand("list", "List devices (no tokens)");
    for (auto* c : {add, revoke, list}) {
        c->add_option("--db", a.db, "Credential file (SQLite, created 0600)")->required();
        c->add_option("--vpp", a.vpp, "The VPP the devices belong to (default pem)");
    }
    for (auto* c : {add, revoke})
        c->add_option("--ids", a.ids, "A device id or a range first-last")->required();
    add->add_option("--kind", a.kind,
                    "Enroll the devices as this kind (water_heater, battery, heat_pump, "
                    "ev_charger): a hello claiming another is refused");
    add->add_option("--rating-kw", a.rating_kw,
                    "With --kind: the packet power a hello may claim at most, kW");
    add->add_option("--capacity-kwh", a.capacity_kwh,
                    "With --kind: the stored energy at the band ceiling a hello may claim at "
                    "most, kWh");
    add->add_option("--tokens-out", a.tokens_out,
                    "Write 'id token' lines to this file (0600) instead of the standard output");

    a.operators_cmd =
        app.add_subcommand("operators", "Manage operator, viewer and grid credentials");
    a.operators_cmd->require_subcommand(1);
    auto* oadd = a.operators_add = a.operators_cmd->add_subcommand(
        "add", "A new credential for a principal (replacing its own); prints the token");
    auto* orevoke = a.operators_revoke =
        a.operators_cmd->add_subcommand("revoke", "Revoke a principal's credential");
    auto* olist = a.operators_list =
        a.operators_cmd->add_subcommand("list", "List principals and their roles (no tokens)");
    for (auto* c : {oadd, orevoke, olist})
        c->add_option("--db", a.db, "Credential file (SQLite, created 0600)")->required();
    for (auto* c : {oadd, orevoke}) c->add_option("--name", a.name, "Principal's name")->required();
    oadd->add_option("--role", a.role, "viewer, operator or grid")->required();
}

bool credential_command_chosen(const CredentialArgs& a) {
    return *a.devices_cmd || *a.operators_cmd;
}

int run_credential_command(const CredentialArgs& a) {
    pg::net::CredentialStore store(a.db);
    if (*a.devices_add) {
        const auto [first, last] = id_range(a.ids);
        const auto enrolled = enrollment_of(a);
        const auto tokens =
            store.add_devices(a.vpp, first, last, [&](std::uint32_t) { return enrolled; });
        if (!a.tokens_out.empty()) {
            pg::net::write_token_file(a.tokens_out, tokens);
            fmt::print(stderr, "{} device credentials for '{}' in {} (tokens in {})\n",
                       tokens.size(), a.vpp, a.db, a.tokens_out);
        } else {
            for (const auto& [id, token] : tokens) fmt::print("{} {}\n", id, token);
        }
    } else if (*a.devices_revoke) {
        const auto [first, last] = id_range(a.ids);
        fmt::print(stderr, "{} devices of '{}' revoked\n", store.revoke_devices(a.vpp, first, last),
                   a.vpp);
    } else if (*a.devices_list) {
        for (const auto& r : store.list_devices(a.vpp))
            fmt::print("{} {} {} {}{}\n", r.vpp, r.id, r.revoked ? "revoked" : "active", r.created,
                       r.enrolled
                           ? fmt::format(" {} {} kW {} kWh", pg::net::to_string(r.enrolled->kind),
                                         r.enrolled->rating_kw, r.enrolled->e_cap_j / 3.6e6)
                           : std::string());
    } else if (*a.operators_add) {
        fmt::print("{}\n", store.add_principal(a.name, role_named(a.role)));
    } else if (*a.operators_revoke) {
        if (!store.revoke_principal(a.name))
            throw pg::core::ConfigError(fmt::format("no principal named '{}' in {}", a.name, a.db));
    } else if (*a.operators_list) {
        for (const auto& r : store.list_principals())
            fmt::print("{} {} {} {}\n", r.name, pg::net::to_string(r.role),
                       r.revoked ? "revoked" : "active", r.created);
    }
    return 0;
}
