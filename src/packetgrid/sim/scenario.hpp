// SPDX-License-Identifier: MIT
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "packetgrid/pem/fleet_vpp.hpp"
#include "packetgrid/sim/reference_signal.hpp"

namespace packetgrid::sim {

/// One VPP of a scenario: a PEM fleet behind a coordinator, following a reference.
struct VppSpec {
    std::string name = "pem";
    /// Only "fleet" so far (a PEM fleet); the grid-scale battery comes with the grid layer.
    std::string kind = "fleet";
    pem::FleetVppOptions vpp;
    /// The reference of a stand-alone fleet run (no grid controller).
    ReferenceOptions reference;
};

/// A scenario as loaded and validated; docs/scenario.md lists every key.
struct Scenario {
    std::string name = "scenario";
    std::uint64_t seed = 1;
    /// Simulated time after t = 0, seconds.
    double duration_s = 3600.0;
    /// Device step, seconds: the PEM request and decision period of every fleet.
    double device_step_s = 2.0;
    /// Time of day at t = 0, hours.
    double start_hour = 6.0;
    /// Period of the rows of timeseries.csv, seconds (a multiple of device_step_s).
    double record_period_s = 2.0;
    std::vector<VppSpec> vpps;

    /// The file it came from (for messages) and the overrides applied to it.
    std::filesystem::path source;
    std::vector<std::string> overrides;
};

/// Loads a scenario strictly: a malformed file, an unknown key, a wrong type or a value that
/// breaks a rule throws core::ConfigError naming file:line:col, the key and the rule; a
/// missing or unreadable file throws core::IoError. `overrides` are "key=value" strings
/// applied before reading, as if written in the file.
Scenario load_scenario(const std::filesystem::path& file,
                       const std::vector<std::string>& overrides = {});
/// Parses a scenario from text (tests; `name` stands in for the file name in messages).
Scenario parse_scenario(const std::string& text,
                        const std::string& name,
                        const std::vector<std::string>& overrides = {});

/// Every value the run uses, as TOML that load_scenario reads back to the same scenario.
std::string resolved_toml(const Scenario& scenario);

}  // namespace packetgrid::sim
