// SPDX-License-Identifier: MIT
#pragma once

// A scenario as loaded: every value typed (kinds are enums, never strings), every key's
// position kept for messages. docs/scenario.md lists every key; its key tables are generated
// from the field lists below and the options structs' own (core/fields.hpp).

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "packetgrid/control/agc.hpp"
#include "packetgrid/control/mpc.hpp"
#include "packetgrid/core/fields.hpp"
#include "packetgrid/grid/dynamics.hpp"
#include "packetgrid/pem/fleet_vpp.hpp"
#include "packetgrid/pem/grid_battery.hpp"
#include "packetgrid/sim/reference_signal.hpp"

namespace packetgrid::sim {

/// A name of 1-32 characters from [a-z0-9_]: VPP and area names, which name CSV columns.
bool is_identifier(const std::string& s);
/// "z" or "zip:PZ,PI,PP[,QZ,QI,QP]" with fractions in [0, 1] summing to 1 (phasor::LoadModel).
bool is_load_model(const std::string& s);
/// Every entry a bus number >= 1.
bool are_bus_numbers(const std::vector<int>& buses);

enum class VppKind {
    kFleet,    ///< a PEM fleet behind its coordinator
    kBattery,  ///< a grid-scale battery
};
inline constexpr std::pair<VppKind, const char*> kVppKindNames[] = {
    {VppKind::kFleet, "fleet"},
    {VppKind::kBattery, "battery"},
};
inline const char* to_string(VppKind k) {
    return core::enum_name<VppKind>(kVppKindNames, k);
}

/// One VPP of a scenario.
struct VppSpec {
    std::string name = "pem";
    VppKind kind = VppKind::kFleet;
    pem::FleetVppOptions vpp;
    pem::GridBatteryOptions battery;
    /// Buses it connects to (its power is spread evenly over them); needed with a grid.
    std::vector<int> buses;
    /// The reference of a stand-alone fleet run (no grid controller).
    ReferenceOptions reference;

    /// The keys every [[vpp]] has; the rest are its kind's (FleetVppOptions and FleetOptions,
    /// or GridBatteryOptions).
    template <class V>
    void visit(V& v) {
        v("name", name, {"", "names the VPP's columns and summary keys"});
        v("kind", kind, {"", "what the VPP is"}, core::EnumNames<VppKind>(kVppKindNames));
        v("buses", buses, {"", "bus numbers it connects to (its power spread evenly)"});
        v.rule("name", name, is_identifier(name), "a name of 1-32 characters from [a-z0-9_]");
        v.rule("buses", buses, are_bus_numbers(buses), "bus numbers >= 1");
    }
};

/// Parameters of one of the case's machines, by its name ([[grid.machine]]).
struct NamedMachine {
    std::string name;
    grid::MachineParams params;
    template <class V>
    void visit(V& v) {
        v("name", name, {"", "the case generator's name (gen_name)"});
        params.visit(v);
    }
};

/// The name of an area of the case ([[grid.area]]).
struct AreaSpec {
    int number = 1;
    std::string name;
    template <class V>
    void visit(V& v) {
        v("number", number, {"", "the case's area number"});
        v("name", name, {"", "names its columns and summary keys"});
        v.rule("name", name, is_identifier(name), "a name of 1-32 characters from [a-z0-9_]");
    }
};

/// How the grid's network and machines run in time.
enum class GridModelKind {
    kDc,  ///< the DC network with classical machines (docs/grid.md)
    kAc,  ///< the phasor-domain AC network with GENROU machines, exciters, governors
};
inline constexpr std::pair<GridModelKind, const char*> kGridModelNames[] = {
    {GridModelKind::kDc, "dc"},
    {GridModelKind::kAc, "ac"},
};
inline const char* to_string(GridModelKind m) {
    return core::enum_name<GridModelKind>(kGridModelNames, m);
}

/// The transmission grid of a scenario ([grid]); absent for a stand-alone fleet run.
struct GridSpec {
    bool enabled = false;
    /// MATPOWER case, relative to the scenario file's folder.
    std::string case_file;
    /// The DC network with classical machines (docs/grid.md), or the phasor-domain AC
    /// network with GENROU machines, exciters and governors (docs/dynamics.md).
    GridModelKind model = GridModelKind::kDc;
    /// With model = "ac": a PSS/E DYR file of the machines' models, relative to the scenario
    /// file; empty: typical models built from the [[grid.machine]] parameters.
    std::string dyr;
    /// With model = "ac": the loads in time. P at constant power by default, as the DC model
    /// has it, so the two models differ by the network alone; Q at constant impedance.
    std::string loads = "zip:0,0,1,1,0,0";
    grid::GridOptions options;
    /// Machine parameters by name; machines not listed take MachineParams' defaults.
    std::vector<NamedMachine> machines;
    /// Area names by number; unnamed areas are "area<number>".
    std::vector<AreaSpec> areas;

    template <class V>
    void visit(V& v) {
        v("case", case_file, {"", "MATPOWER case, relative to the scenario file"});
        v("model", model, {"", "dc (DC network, classical machines) or ac (phasor dynamics)"},
          core::EnumNames<GridModelKind>(kGridModelNames));
        v("dyr", dyr, {"", "ac only: PSS/E DYR file of the machines (default: typical models)"});
        v("loads", loads, {"", "ac only: z or zip:PZ,PI,PP[,QZ,QI,QP] (fractions)"});
        options.visit(v);
        v.rule("case", case_file, !case_file.empty(), "[grid] names a MATPOWER case file");
        v.rule("dyr", dyr, dyr.empty() || model == GridModelKind::kAc,
               "dyr only with model = \"ac\"");
        v.rule("loads", loads, is_load_model(loads),
               "z or zip:PZ,PI,PP[,QZ,QI,QP], fractions in [0, 1] summing to 1");
    }
};

struct AgcSpec {
    double period_s = 4.0;
    std::vector<control::AreaAgcOptions> areas;
    template <class V>
    void visit(V& v) {
        v("period_s", period_s, {"s", "AGC cycle, a whole number of grid steps"});
    }
};

/// The energy-aware MPC ([mpc], controller = "mpc"): it dispatches one area's machines and
/// VPPs; that area's [[agc.area]] runs between its solves as the residual AGC on the
/// machines only; other areas keep their AGC.
struct MpcSpec {
    std::string area;
    control::MpcOptions options;
    /// c_G of Eq. (1a) per machine, $/h per MW^2; a machine not listed takes its gencost
    /// quadratic coefficient (the curvature of its cost, which is what a deviation from the
    /// economic dispatch costs to second order).
    std::vector<std::pair<std::string, double>> deviation_cost;
    /// The MPC plans a PEM fleet up to this fraction of its reported power limits: the
    /// reported sustained limit runs a few percent above what a fleet near its offer delivers
    /// for long (docs/pem.md), and a plan held at the limit for an hour would show it.
    double fleet_limit_fraction = 0.9;

    template <class V>
    void visit(V& v) {
        v("area", area, {"", "the area the MPC controls"});
        options.visit(v);
        v("fleet_limit_fraction", fleet_limit_fraction,
          {"", "share of a PEM fleet's reported limits a plan may use"});
        v.rule("area", area, !area.empty(), "[mpc] names the area it controls");
        PG_RULE(v, fleet_limit_fraction, fleet_limit_fraction > 0.0 && fleet_limit_fraction <= 1.0);
    }
};

enum class EventKind { kLoadStep, kMachineTrip, kBranchTrip };
inline constexpr std::pair<EventKind, const char*> kEventKindNames[] = {
    {EventKind::kLoadStep, "load_step"},
    {EventKind::kMachineTrip, "machine_trip"},
    {EventKind::kBranchTrip, "branch_trip"},
};
inline const char* to_string(EventKind k) {
    return core::enum_name<EventKind>(kEventKindNames, k);
}

/// A disturbance at an exact time: load_step (area or buses, delta_mw), machine_trip
/// (unit) or branch_trip (branch, its 1-based row in the case). What it names is checked
/// against the case when the engine is built.
struct EventSpec {
    double t_s = 0.0;
    EventKind kind = EventKind::kLoadStep;
    std::string area;
    std::vector<int> buses;
    double delta_mw = 0.0;
    std::string unit;
    std::int64_t branch = 0;

    template <class V>
    void visit(V& v) {
        v("t_s", t_s, {"s", "when, on a grid step inside the run"});
        v("kind", kind, {"", "what happens"}, core::EnumNames<EventKind>(kEventKindNames));
        v("area", area, {"", "load_step: the area whose load steps"});
        v("buses", buses, {"", "load_step: or the buses whose load steps"});
        v("delta_mw", delta_mw, {"MW", "load_step: the change of load"});
        v("unit", unit, {"", "machine_trip: the machine"});
        v("branch", branch, {"", "branch_trip: the case's 1-based branch row"});
        v.rule("buses", buses, are_bus_numbers(buses), "bus numbers >= 1");
        v.rule("area", area, kind != EventKind::kLoadStep || area.empty() != buses.empty(),
               "a load_step names either an area or buses");
        v.rule("unit", unit, kind != EventKind::kMachineTrip || !unit.empty(),
               "a machine_trip names its unit");
        v.rule("branch", branch, kind != EventKind::kBranchTrip || branch >= 1,
               "a branch_trip names a row >= 1");
        // 100 GW: above any interconnection's largest credible contingency by far.
        PG_RULE(v, delta_mw, delta_mw >= -1e5 && delta_mw <= 1e5);
    }
};

/// How the scenario is controlled.
enum class Controller {
    kReference,  ///< no grid: each VPP follows its own reference signal
    kDroop,      ///< a grid with primary control only
    kAgc,        ///< droop and AGC
    kMpc,        ///< droop, the energy-aware MPC of Eq. (1) and the residual AGC
};
inline constexpr std::pair<Controller, const char*> kControllerNames[] = {
    {Controller::kReference, "reference"},
    {Controller::kDroop, "droop"},
    {Controller::kAgc, "agc"},
    {Controller::kMpc, "mpc"},
};
inline const char* to_string(Controller c) {
    return core::enum_name<Controller>(kControllerNames, c);
}

/// Where a key was written: a file position, or a --set override.
struct SourcePosition {
    std::string file;
    int line = 0;
    int column = 0;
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
    Controller controller = Controller::kReference;
    GridSpec grid;
    AgcSpec agc;
    MpcSpec mpc;
    std::vector<EventSpec> events;

    /// The file it came from (for messages) and the overrides applied to it.
    std::filesystem::path source;
    std::vector<std::string> overrides;
    /// Where each key and table was written, by its path ("event[0].unit", "vpp[1]").
    std::map<std::string, SourcePosition> positions;

    /// The top-level keys (the tables are read on their own).
    template <class V>
    void visit(V& v) {
        v("name", name, {"", "names the run"});
        v("seed", seed, {"", "seed of every random stream"});
        v("duration_s", duration_s, {"s", "simulated time after t = 0"});
        v("device_step_s", device_step_s,
          {"s", "device step: the PEM request and decision period"});
        v("start_hour", start_hour, {"h", "time of day at t = 0"});
        v("record_period_s", record_period_s, {"s", "period of the rows of timeseries.csv"});
        v("controller", controller, {"", "how the scenario is controlled"},
          core::EnumNames<Controller>(kControllerNames));
        v.rule("name", name,
               !name.empty() && name.size() <= 64 && name.find_first_of("/\\") == std::string::npos,
               "1-64 characters, no path separators");
        PG_RULE(v, duration_s, duration_s > 0.0 && duration_s <= 30 * 86400.0);
        v.rule("device_step_s", device_step_s,
               core::is_whole_us(device_step_s) && device_step_s <= 3600.0,
               "whole microseconds, at most 3600 s");
        PG_RULE(v, start_hour, start_hour >= 0.0 && start_hour < 24.0);
        v.rule("record_period_s", record_period_s,
               core::steps_per(core::SimTime::from_seconds(record_period_s),
                               core::SimTime::from_seconds(device_step_s)) > 0,
               "a whole number of device steps");
        v.rule("duration_s", duration_s,
               core::steps_per(core::SimTime::from_seconds(duration_s),
                               core::SimTime::from_seconds(device_step_s)) > 0,
               "a whole number of device steps");
    }

    /// The name of area `number`: its [[grid.area]] name, else "area<number>".
    std::string area_name(int number) const;

    /// A refusal of `key` in the table at `table` ("" for the top level), placed where the
    /// key was written (or its table, or the file).
    core::Refusal refusal(const std::string& table,
                          const std::string& key,
                          std::string value,
                          std::string rule) const;
    /// Throws core::ConfigError with that refusal.
    [[noreturn]] void refuse(const std::string& table,
                             const std::string& key,
                             std::string value,
                             std::string rule) const;
};

/// The largest scenario file load_scenario reads: thousands of times the biggest real one,
/// and a bound on what a path such as /dev/zero could make it hold in memory.
inline constexpr std::uintmax_t kMaxScenarioFileBytes = 16u << 20;

/// Loads a scenario strictly: a malformed file, an unknown key, a wrong type or a value that
/// breaks a rule throws core::ConfigError naming file:line:col, the key and the rule; a
/// missing or unreadable file, one that is not a regular file, or one over
/// kMaxScenarioFileBytes throws core::IoError. `overrides` are "key=value" strings applied
/// before reading, as if written in the file.
Scenario load_scenario(const std::filesystem::path& file,
                       const std::vector<std::string>& overrides = {});
/// Parses a scenario from text (tests; `name` stands in for the file name in messages).
Scenario parse_scenario(const std::string& text,
                        const std::string& name,
                        const std::vector<std::string>& overrides = {});

/// Every value the run uses, as TOML that load_scenario reads back to the same scenario.
std::string resolved_toml(const Scenario& scenario);

/// The key tables of docs/scenario.md (Markdown), generated from the field lists: every
/// key of every table with its unit, default, rule and meaning. A test keeps the document
/// equal to it; `packetgrid scenario-keys` prints it.
std::string scenario_key_tables();
/// docs/scenario.md's output tables (the VPP report's fields, summary.json's figures per VPP),
/// generated from their field lists (`packetgrid scenario-keys --outputs`).
std::string output_field_tables();

}  // namespace packetgrid::sim
