// SPDX-License-Identifier: MIT
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "packetgrid/control/agc.hpp"
#include "packetgrid/control/mpc.hpp"
#include "packetgrid/grid/dynamics.hpp"
#include "packetgrid/pem/fleet_vpp.hpp"
#include "packetgrid/pem/grid_battery.hpp"
#include "packetgrid/sim/reference_signal.hpp"

namespace packetgrid::sim {

/// One VPP of a scenario: a PEM fleet behind a coordinator, or a grid-scale battery.
struct VppSpec {
    std::string name = "pem";
    /// "fleet" (a PEM fleet behind its coordinator) or "battery" (grid-scale battery).
    std::string kind = "fleet";
    pem::FleetVppOptions vpp;
    pem::GridBatteryOptions battery;
    /// Buses it connects to (its power is spread evenly over them); needed with a grid.
    std::vector<int> buses;
    /// The reference of a stand-alone fleet run (no grid controller).
    ReferenceOptions reference;
};

struct MachineSpecToml {
    std::string name;
    grid::MachineParams params;
};

struct AreaSpec {
    int number = 1;
    std::string name;
};

/// The transmission grid of a scenario ([grid]); absent for a stand-alone fleet run.
struct GridSpec {
    bool enabled = false;
    /// MATPOWER case, relative to the scenario file's folder.
    std::string case_file;
    grid::GridOptions options;
    /// Machine parameters by name; machines not listed take MachineParams' defaults.
    std::vector<MachineSpecToml> machines;
    /// Area names by number; unnamed areas are "area<number>".
    std::vector<AreaSpec> areas;
};

struct AgcSpec {
    double period_s = 4.0;
    std::vector<control::AreaAgcOptions> areas;
};

/// The energy-aware MPC ([mpc], controller = "mpc"): it dispatches one area's machines and
/// VPPs; that area's [[agc.area]] runs between its solves as the residual AGC on the
/// machines only; other areas keep their AGC.
struct MpcSpec {
    std::string area;
    control::MpcOptions options;
    /// "ipm" (ours) or "ipopt".
    std::string backend = "ipm";
    /// c_G of Eq. (1a) per machine, $/h per MW^2; a machine not listed takes its gencost
    /// quadratic coefficient (the curvature of its cost, which is what a deviation from the
    /// economic dispatch costs to second order).
    std::vector<std::pair<std::string, double>> deviation_cost;
    /// The MPC plans a PEM fleet up to this fraction of its reported power limits: the
    /// reported sustained limit runs a few percent above what a fleet near its offer delivers
    /// for long (docs/pem.md), and a plan held at the limit for an hour would show it.
    double fleet_limit_fraction = 0.9;
};

/// A disturbance at an exact time: load_step (area or buses, delta_mw), machine_trip
/// (unit) or branch_trip (branch, its 1-based row in the case).
struct EventSpec {
    double t_s = 0.0;
    std::string kind = "load_step";
    std::string area;
    std::vector<int> buses;
    double delta_mw = 0.0;
    std::string unit;
    std::int64_t branch = 0;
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
    /// "reference" (each VPP follows its own reference signal, no grid), "droop" (grid with
    /// primary control only), "agc" or "mpc".
    std::string controller = "reference";
    GridSpec grid;
    AgcSpec agc;
    MpcSpec mpc;
    std::vector<EventSpec> events;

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
