// SPDX-License-Identifier: MIT
#include "packetgrid/sim/scenario.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/sim_time.hpp"
#include "packetgrid/phasor/transient_simulation.hpp"
#include "packetgrid/sim/detail/toml_fields.hpp"

namespace packetgrid::sim {

using core::ConfigError;
using core::Refusal;
using detail::TomlReader;
using detail::TomlWriter;

bool is_load_model(const std::string& s) {
    try {
        phasor::parse_load_model(s, "loads");
        return true;
    } catch (const core::ConfigError&) {
        return false;
    }
}

bool is_identifier(const std::string& s) {
    if (s.empty() || s.size() > 32) return false;
    for (char c : s)
        if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) return false;
    return true;
}

bool are_bus_numbers(const std::vector<int>& buses) {
    for (int b : buses)
        if (b < 1) return false;
    return true;
}

std::string Scenario::area_name(int number) const {
    for (const auto& a : grid.areas)
        if (a.number == number) return a.name;
    return "area" + std::to_string(number);
}

Refusal Scenario::refusal(const std::string& table,
                          const std::string& key,
                          std::string value,
                          std::string rule) const {
    Refusal r = Refusal::of(key, std::move(value), std::move(rule));
    r.path = table;
    auto it = positions.find(table.empty() ? key : table + "." + key);
    if (it == positions.end()) it = positions.find(table);
    if (it != positions.end()) {
        r.file = it->second.file;
        r.line = it->second.line;
        r.column = it->second.column;
    } else {
        r.file = source.string();
    }
    return r;
}

void Scenario::refuse(const std::string& table,
                      const std::string& key,
                      std::string value,
                      std::string rule) const {
    throw ConfigError(refusal(table, key, std::move(value), std::move(rule)));
}

namespace {

// The rules of a struct's field list, placed at their keys in the table `r` read.
template <class T>
void check_fields(const TomlReader& r, const T& fields) {
    Refusal why;
    if (!core::check_rules(fields, &why)) r.refuse(std::move(why));
}

std::string index_path(const std::string& base, const char* key, std::size_t i) {
    return (base.empty() ? std::string() : base + ".") + key + "[" + std::to_string(i) + "]";
}

// Every table of the array `key` in `parent` into `out`, each read by its field list, with
// no other key, and checked by `check(reader, item)`.
template <class T, class Check>
void read_tables(
    TomlReader& parent, const char* key, std::vector<T>& out, Scenario& sc, Check check) {
    const auto tables = parent.array_of_tables(key);
    for (std::size_t i = 0; i < tables.size(); ++i) {
        TomlReader r(*tables[i], index_path(parent.path(), key, i), &sc.positions);
        T& item = out.emplace_back();
        r.read_fields(item);
        r.finish();
        check(r, item);
    }
}

void read_fleet(TomlReader& r, VppSpec& spec, Scenario& sc) {
    auto& fo = spec.vpp.fleet;
    fo.device_step_s = sc.device_step_s;
    fo.start_hour = sc.start_hour;
    r.read_fields(spec.vpp);
    r.read_fields(fo);
    auto* positions = &sc.positions;
    if (const toml::table* ct = r.table("coordinator")) {
        TomlReader cr(*ct, r.path() + ".coordinator", positions);
        cr.read_fields(spec.vpp.coordinator);
        cr.finish();
        cr.check(spec.vpp.coordinator);
    }
    if (const toml::table* pt = r.table("pem")) {
        TomlReader pr(*pt, r.path() + ".pem", positions);
        pr.read_fields(fo.pem);
        pr.finish();
        pr.check(fo.pem);
    }
    const auto devices = r.array_of_tables("devices");
    for (std::size_t i = 0; i < devices.size(); ++i) {
        TomlReader dr(*devices[i], index_path(r.path(), "devices", i), positions);
        std::string type;
        dr.read("type", type);
        auto read_group = [&dr](auto& groups) {
            dr.read_fields(groups.emplace_back());
            dr.finish();
            dr.check(groups.back());
        };
        if (type == "water_heater") {
            read_group(fo.water_heaters);
        } else if (type == "battery") {
            read_group(fo.batteries);
        } else if (type == "heat_pump") {
            read_group(fo.heat_pumps);
        } else if (type == "ev_charger") {
            read_group(fo.ev_chargers);
        } else {
            dr.refuse(Refusal::of("type", core::value_text(type),
                                  "one of water_heater, battery, heat_pump, ev_charger"));
        }
    }
    if (devices.empty())
        r.refuse(Refusal::of("devices", "[]",
                             "a fleet has at least one [[" + r.path() + ".devices]] group"));
    if (const toml::table* rt = r.table("reference")) {
        TomlReader rr(*rt, r.path() + ".reference", positions);
        rr.read_fields(spec.reference);
        rr.finish();
        rr.check(spec.reference);
    }
    r.finish();
    r.check(spec.vpp);
}

VppSpec read_vpp(const toml::table& t, const std::string& path, Scenario& sc) {
    VppSpec spec;
    TomlReader r(t, path, &sc.positions);
    r.read_fields(spec);
    check_fields(r, spec);
    if (spec.kind == VppKind::kBattery) {
        r.read_fields(spec.battery);
        r.finish();
        r.check(spec.battery);
    } else {
        read_fleet(r, spec, sc);
    }
    return spec;
}

void read_grid(TomlReader& r, Scenario& sc) {
    const toml::table* gt = r.table("grid");
    if (gt == nullptr) return;
    TomlReader gr(*gt, "grid", &sc.positions);
    sc.grid.enabled = true;
    gr.read_fields(sc.grid);
    read_tables(gr, "machine", sc.grid.machines, sc,
                [](const TomlReader& mr, const NamedMachine& m) { mr.check(m.params); });
    read_tables(gr, "area", sc.grid.areas, sc,
                [](const TomlReader& ar, const AreaSpec& a) { check_fields(ar, a); });
    gr.finish();
    check_fields(gr, sc.grid);
    gr.check(sc.grid.options);
}

void read_agc(TomlReader& r, Scenario& sc) {
    const toml::table* at = r.table("agc");
    if (at == nullptr) return;
    TomlReader ar(*at, "agc", &sc.positions);
    ar.read_fields(sc.agc);
    const auto areas = ar.array_of_tables("area");
    for (std::size_t i = 0; i < areas.size(); ++i) {
        TomlReader aa(*areas[i], index_path("agc", "area", i), &sc.positions);
        control::AreaAgcOptions& o = sc.agc.areas.emplace_back();
        aa.read_fields(o);
        read_tables(aa, "participant", o.participants, sc,
                    [](const TomlReader& pr, const control::AgcParticipant& p) { pr.check(p); });
        aa.finish();
        aa.check(o);
    }
    ar.finish();
    if (core::steps_per(core::SimTime::from_seconds(sc.agc.period_s),
                        core::SimTime::from_seconds(sc.grid.options.step_s)) <= 0)
        ar.refuse(Refusal::of("period_s", core::value_text(sc.agc.period_s),
                              "a whole number of grid steps"));
}

void read_mpc(TomlReader& r, Scenario& sc) {
    const toml::table* mt = r.table("mpc");
    if (mt == nullptr) return;
    TomlReader mr(*mt, "mpc", &sc.positions);
    mr.read_fields(sc.mpc);
    if (const toml::table* ct = mr.table("deviation_cost")) {
        TomlReader cr(*ct, "mpc.deviation_cost", &sc.positions);
        for (const std::string& name : cr.keys()) {
            double c = 0.0;
            cr.read(name.c_str(), c);
            if (!(c > 0.0)) cr.refuse(Refusal::of(name, core::value_text(c), "deviation_cost > 0"));
            sc.mpc.deviation_cost.emplace_back(name, c);
        }
        cr.finish();
    }
    mr.finish();
    mr.check(sc.mpc.options);
    check_fields(mr, sc.mpc);
}

void read_events(TomlReader& r, Scenario& sc) {
    const auto events = r.array_of_tables("event");
    const auto grid_step = core::SimTime::from_seconds(sc.grid.options.step_s);
    for (std::size_t i = 0; i < events.size(); ++i) {
        TomlReader er(*events[i], index_path("", "event", i), &sc.positions);
        EventSpec& e = sc.events.emplace_back();
        er.read_fields(e);
        er.finish();
        if (!sc.grid.enabled)
            er.refuse(
                Refusal::of("kind", core::value_text(to_string(e.kind)), "events need a [grid]"));
        check_fields(er, e);
        const bool on_step =
            core::is_whole_us(e.t_s) && core::SimTime::from_seconds(e.t_s).us % grid_step.us == 0;
        if (!(e.t_s >= 0.0 && e.t_s < sc.duration_s && on_step))
            er.refuse(Refusal::of("t_s", core::value_text(e.t_s),
                                  "0 <= t_s < duration_s, on a grid step"));
    }
}

// The rules that tie the controller to the tables present.
void check_controller(const TomlReader& r, const Scenario& sc) {
    const std::string c = core::value_text(std::string(to_string(sc.controller)));
    if (sc.controller != Controller::kReference && !sc.grid.enabled)
        r.refuse(Refusal::of("controller", c, "droop, agc and mpc need a [grid]"));
    if (sc.controller == Controller::kReference && sc.grid.enabled)
        r.refuse(Refusal::of("controller", c, "a scenario with a [grid] uses droop, agc or mpc"));
    if (sc.controller == Controller::kAgc && sc.agc.areas.empty())
        r.refuse(Refusal::of("controller", c, "agc needs at least one [[agc.area]]"));
    if (sc.controller == Controller::kMpc && sc.mpc.area.empty())
        r.refuse(Refusal::of("controller", c, "mpc needs an [mpc] table with its area"));
}

Scenario read_scenario(toml::table& root,
                       const std::filesystem::path& source,
                       const std::vector<std::string>& overrides) {
    for (const auto& o : overrides) detail::apply_override(root, o);
    Scenario sc;
    sc.source = source;
    sc.overrides = overrides;
    TomlReader r(root, "", &sc.positions);
    r.read_fields(sc);
    if (!root.contains("record_period_s")) sc.record_period_s = sc.device_step_s;
    check_fields(r, sc);
    const auto vpps = r.array_of_tables("vpp");
    if (vpps.empty() && !root.contains("grid"))
        r.refuse(Refusal::of("vpp", "[]", "a scenario without a [grid] has at least one [[vpp]]"));
    std::set<std::string> names;
    for (std::size_t i = 0; i < vpps.size(); ++i) {
        VppSpec v = read_vpp(*vpps[i], index_path("", "vpp", i), sc);
        if (!names.insert(v.name).second)
            sc.refuse(index_path("", "vpp", i), "name", core::value_text(v.name),
                      "VPP names are unique");
        sc.vpps.push_back(std::move(v));
    }
    read_grid(r, sc);
    read_agc(r, sc);
    read_mpc(r, sc);
    check_controller(r, sc);
    read_events(r, sc);
    const double unit_step_s = sc.grid.enabled ? sc.grid.options.step_s : sc.device_step_s;
    for (std::size_t i = 0; i < sc.vpps.size(); ++i) {
        sc.vpps[i].battery.step_s = unit_step_s;
        if (sc.grid.enabled && sc.vpps[i].buses.empty())
            sc.refuse(index_path("", "vpp", i), "buses", "[]", "a VPP on a grid names its buses");
    }
    r.finish();
    return sc;
}

toml::table parse_text(const std::string& text, const std::string& name) {
    try {
        return toml::parse(text, name);
    } catch (const toml::parse_error& e) {
        throw ConfigError(detail::where(detail::position_of(e.source())) +
                          ": malformed TOML: " + std::string(e.description()));
    }
}

// The file's text, read to at most kMaxScenarioFileBytes: a device or a FIFO named as the
// scenario (the probe's /dev/zero) would otherwise be read without end.
std::string read_scenario_file(const std::filesystem::path& file) {
    // Checked before it is opened: opening a FIFO for reading blocks until a writer comes.
    std::error_code ec;
    if (!std::filesystem::exists(file, ec))
        throw core::IoError(file.string() + ": no such scenario file");
    if (!std::filesystem::is_regular_file(file, ec))
        throw core::IoError(file.string() + ": the scenario is not a regular file");
    std::ifstream in(file, std::ios::binary);
    if (!in) throw core::IoError(file.string() + ": cannot read the scenario file");
    std::string text;
    char chunk[1 << 16];
    while (in.read(chunk, sizeof chunk) || in.gcount() > 0) {
        text.append(chunk, static_cast<std::size_t>(in.gcount()));
        if (text.size() > kMaxScenarioFileBytes)
            throw core::IoError(fmt::format("{}: the scenario file is over its limit of {} MiB",
                                            file.string(), kMaxScenarioFileBytes >> 20));
    }
    if (in.bad()) throw core::IoError(file.string() + ": cannot read the scenario file");
    return text;
}

}  // namespace

Scenario parse_scenario(const std::string& text,
                        const std::string& name,
                        const std::vector<std::string>& overrides) {
    toml::table root = parse_text(text, name);
    return read_scenario(root, name, overrides);
}

Scenario load_scenario(const std::filesystem::path& file,
                       const std::vector<std::string>& overrides) {
    toml::table root = parse_text(read_scenario_file(file), file.string());
    return read_scenario(root, file, overrides);
}

namespace {

// A table of one struct's fields.
template <class T>
toml::table fields_table(const T& fields) {
    toml::table t;
    TomlWriter(t).write_fields(fields);
    return t;
}

toml::table grid_table(const GridSpec& g) {
    toml::table t = fields_table(g);
    toml::array machines, areas;
    for (const auto& m : g.machines) machines.push_back(fields_table(m));
    for (const auto& a : g.areas) areas.push_back(fields_table(a));
    if (!machines.empty()) t.insert("machine", std::move(machines));
    if (!areas.empty()) t.insert("area", std::move(areas));
    return t;
}

toml::table agc_table(const AgcSpec& agc) {
    toml::table t = fields_table(agc);
    toml::array areas;
    for (const auto& o : agc.areas) {
        toml::table at = fields_table(o);
        toml::array parts;
        for (const auto& p : o.participants) parts.push_back(fields_table(p));
        at.insert("participant", std::move(parts));
        areas.push_back(std::move(at));
    }
    t.insert("area", std::move(areas));
    return t;
}

toml::table mpc_table(const MpcSpec& mpc) {
    toml::table t = fields_table(mpc);
    if (!mpc.deviation_cost.empty()) {
        toml::table c;
        for (const auto& [name, v] : mpc.deviation_cost) c.insert(name, v);
        t.insert("deviation_cost", std::move(c));
    }
    return t;
}

toml::table vpp_table(const VppSpec& v) {
    toml::table t = fields_table(v);
    if (v.kind == VppKind::kBattery) {
        TomlWriter(t).write_fields(v.battery);
        return t;
    }
    TomlWriter(t).write_fields(v.vpp);
    TomlWriter(t).write_fields(v.vpp.fleet);
    t.insert("coordinator", fields_table(v.vpp.coordinator));
    t.insert("pem", fields_table(v.vpp.fleet.pem));
    toml::array devices;
    auto add_groups = [&devices](const auto& groups, const char* type) {
        for (const auto& g : groups) {
            toml::table d = fields_table(g);
            d.insert("type", type);
            devices.push_back(std::move(d));
        }
    };
    add_groups(v.vpp.fleet.water_heaters, "water_heater");
    add_groups(v.vpp.fleet.batteries, "battery");
    add_groups(v.vpp.fleet.heat_pumps, "heat_pump");
    add_groups(v.vpp.fleet.ev_chargers, "ev_charger");
    t.insert("devices", std::move(devices));
    t.insert("reference", fields_table(v.reference));
    return t;
}

}  // namespace

std::string resolved_toml(const Scenario& sc) {
    toml::table root = fields_table(sc);
    if (sc.grid.enabled) root.insert("grid", grid_table(sc.grid));
    if (!sc.agc.areas.empty()) root.insert("agc", agc_table(sc.agc));
    if (!sc.mpc.area.empty()) root.insert("mpc", mpc_table(sc.mpc));
    if (!sc.events.empty()) {
        toml::array events;
        for (const auto& e : sc.events) events.push_back(fields_table(e));
        root.insert("event", std::move(events));
    }
    toml::array vpps;
    for (const auto& v : sc.vpps) vpps.push_back(vpp_table(v));
    root.insert("vpp", std::move(vpps));
    std::ostringstream os;
    os << "# Every value used by the run of '" << sc.name << "' (from " << sc.source.string();
    for (const auto& o : sc.overrides) os << ", --set " << o;
    os << ").\n" << root << "\n";
    return os.str();
}

}  // namespace packetgrid::sim
