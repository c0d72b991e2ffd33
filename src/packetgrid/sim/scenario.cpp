// SPDX-License-Identifier: MIT
#include "packetgrid/sim/scenario.hpp"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"
#include "packetgrid/core/sim_time.hpp"
#include "packetgrid/sim/toml_fields.hpp"

namespace packetgrid::sim {

using core::ConfigError;

namespace {

// Field lists: one per options struct, shared by the reader and the writer. They are the
// scenario format (docs/scenario.md); add a field here and both directions know it.

template <class V, class T>
void visit_water_heater(V& v, T& o) {
    v("count", o.count);
    v("power_kw", o.power_kw);
    v("tank_gal", o.tank_gal);
    v("ua_btu_per_h_f", o.ua_btu_per_h_f);
    v("ua_spread", o.ua_spread);
    v("inlet_f", o.inlet_f);
    v("ambient_f", o.ambient_f);
    v("setpoint_mean_f", o.setpoint_mean_f);
    v("setpoint_sd_f", o.setpoint_sd_f);
    v("band_half_width_f", o.band_half_width_f);
    v("draw_gal_per_day_min", o.draw_gal_per_day_min);
    v("draw_gal_per_day_max", o.draw_gal_per_day_max);
    v("draw_flow_gpm_min", o.draw_flow_gpm_min);
    v("draw_flow_gpm_max", o.draw_flow_gpm_max);
    v("draw_duration_median_min", o.draw_duration_median_min);
    v("draw_duration_sigma", o.draw_duration_sigma);
}

template <class V, class T>
void visit_battery(V& v, T& o) {
    v("count", o.count);
    v("power_kw", o.power_kw);
    v("capacity_kwh", o.capacity_kwh);
    v("eta_ch", o.eta_ch);
    v("eta_dis", o.eta_dis);
    v("soc_min", o.soc_min);
    v("soc_max", o.soc_max);
    v("soc_set", o.soc_set);
}

template <class V, class T>
void visit_pem(V& v, T& o) {
    v("packet_s", o.packet_s);
    v("mttr_s", o.mttr_s);
    v("reentry_margin", o.reentry_margin);
    v("lockout_s", o.lockout_s);
}

template <class V, class T>
void visit_reference(V& v, T& o) {
    v("points", o.points);
    v("regulation_mw", o.regulation_mw);
    v("regulation_start_s", o.regulation_start_s);
    v("regulation_end_s", o.regulation_end_s);
    v("regulation_min_period_s", o.regulation_min_period_s);
    v("regulation_max_period_s", o.regulation_max_period_s);
}

template <class V, class T>
void visit_grid_battery(V& v, T& o) {
    v("power_mw", o.power_mw);
    v("capacity_mwh", o.capacity_mwh);
    v("soc_min", o.soc_min);
    v("soc_max", o.soc_max);
    v("soc_initial", o.soc_initial);
    v("eta_ch", o.eta_ch);
    v("eta_dis", o.eta_dis);
    v("ramp_mw_per_s", o.ramp_mw_per_s);
}

template <class V, class T>
void visit_machine(V& v, T& o) {
    v("h_s", o.h_s);
    v("d_pu", o.d_pu);
    v("xd_pu", o.xd_pu);
    v("r_pu", o.r_pu);
    v("t1_s", o.t1_s);
    v("t2_s", o.t2_s);
    v("t3_s", o.t3_s);
    v("dt_pu", o.dt_pu);
}

template <class V, class T>
void visit_area_agc(V& v, T& o) {
    v("ki_per_s", o.ki_per_s);
    v("kp", o.kp);
    v("bias_mw_per_hz", o.bias_mw_per_hz);
}

template <class V, class T>
void visit_mpc(V& v, T& o) {
    v("sample_s", o.sample_s);
    v("balance_penalty_per_mw", o.balance_penalty_per_mw);
    v("line_penalty_per_mw", o.line_penalty_per_mw);
    v("soc_penalty_per_mwh", o.soc_penalty_per_mwh);
    v("vpp_regularization", o.vpp_regularization);
    v("throughput_cost_per_mw", o.throughput_cost_per_mw);
    v("lazy_margin", o.lazy_margin);
    v("lazy_lines", o.lazy_lines);
    v("retry_with_ipopt", o.retry_with_ipopt);
    v("tolerance", o.qp.tolerance);
    v("time_limit_ms", o.qp.time_limit_ms);
}

template <class V, class T>
void visit_participant(V& v, T& o) {
    v("unit", o.unit);
    v("factor", o.factor);
    v("ramp_mw_per_s", o.ramp_mw_per_s);
}

std::vector<int> to_ints(const TomlReader& r, const char* key, const std::vector<double>& v) {
    std::vector<int> out;
    for (double x : v) {
        if (x != std::round(x) || x < 1 || x > 1e9)
            r.refuse(std::string(key) + " violates a list of bus numbers (positive integers)");
        out.push_back(static_cast<int>(x));
    }
    return out;
}

template <class Options>
void check(const TomlReader& r, const Options& o) {
    std::string why;
    if (!o.is_valid(&why)) r.refuse(why);
}

std::string index_path(const std::string& base, const char* key, std::size_t i) {
    return base + "." + key + "[" + std::to_string(i) + "]";
}

bool is_identifier(const std::string& s) {
    if (s.empty() || s.size() > 32) return false;
    for (char c : s)
        if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) return false;
    return true;
}

VppSpec read_vpp(const toml::table& t, const std::string& path, const Scenario& sc) {
    VppSpec spec;
    TomlReader r(t, path);
    r("name", spec.name);
    r("kind", spec.kind);
    if (!is_identifier(spec.name))
        r.refuse("name = '" + spec.name + "' violates a name of 1-32 characters from [a-z0-9_]");
    if (spec.kind != "fleet" && spec.kind != "battery")
        r.refuse("kind = '" + spec.kind + "' violates kind is one of: fleet, battery");
    std::vector<double> buses;
    r("buses", buses);
    spec.buses = to_ints(r, "buses", buses);
    if (spec.kind == "battery") {
        visit_grid_battery(r, spec.battery);
        r.finish();
        check(r, spec.battery);
        return spec;
    }
    auto& fo = spec.vpp.fleet;
    fo.device_step_s = sc.device_step_s;
    fo.start_hour = sc.start_hour;
    r("offer_mw", spec.vpp.offer_mw);
    r("burn_in_h", fo.burn_in_h);
    std::string burn_in_mode = spec.vpp.burn_in_coordinated ? "coordinated" : "uncoordinated";
    r("burn_in_mode", burn_in_mode);
    if (burn_in_mode != "coordinated" && burn_in_mode != "uncoordinated")
        r.refuse("burn_in_mode = '" + burn_in_mode +
                 "' violates burn_in_mode is coordinated or uncoordinated");
    spec.vpp.burn_in_coordinated = burn_in_mode == "coordinated";
    r("draw_profile", fo.draw_profile);

    if (const toml::table* ct = r.table("coordinator")) {
        TomlReader cr(*ct, path + ".coordinator");
        std::string rule = pem::to_string(spec.vpp.coordinator.rule);
        cr("rule", rule);
        if (!pem::parse_coordinator_rule(rule, &spec.vpp.coordinator.rule))
            cr.refuse("rule = '" + rule +
                      "' violates rule is one of: threshold, closest, predictive, grant_all");
        cr("max_grants_per_step", spec.vpp.coordinator.max_grants_per_step);
        cr("max_ramp_mw_per_s", spec.vpp.coordinator.max_ramp_mw_per_s);
        cr.finish();
        check(cr, spec.vpp.coordinator);
    }
    if (const toml::table* pt = r.table("pem")) {
        TomlReader pr(*pt, path + ".pem");
        visit_pem(pr, fo.pem);
        pr.finish();
        check(pr, fo.pem);
    }
    const auto devices = r.array_of_tables("devices");
    for (std::size_t i = 0; i < devices.size(); ++i) {
        TomlReader dr(*devices[i], index_path(path, "devices", i));
        std::string type;
        dr("type", type);
        if (type == "water_heater") {
            pem::WaterHeaterOptions o;
            visit_water_heater(dr, o);
            dr.finish();
            check(dr, o);
            fo.water_heaters.push_back(o);
        } else if (type == "battery") {
            pem::BatteryOptions o;
            visit_battery(dr, o);
            dr.finish();
            check(dr, o);
            fo.batteries.push_back(o);
        } else {
            dr.refuse("type = '" + type + "' violates type is one of: water_heater, battery");
        }
    }
    if (devices.empty())
        r.refuse("devices = [] violates a fleet has at least one [[" + path + ".devices]] group");
    if (const toml::table* rt = r.table("reference")) {
        TomlReader rr(*rt, path + ".reference");
        visit_reference(rr, spec.reference);
        rr.finish();
        check(rr, spec.reference);
    }
    r.finish();
    std::string why;
    if (!spec.vpp.is_valid(&why)) r.refuse(why);
    return spec;
}

void read_grid_parts(TomlReader& r, Scenario& sc) {
    r("controller", sc.controller);
    if (sc.controller != "reference" && sc.controller != "droop" && sc.controller != "agc" &&
        sc.controller != "mpc")
        r.refuse("controller = '" + sc.controller +
                 "' violates controller is one of: reference, droop, agc, mpc");
    if (const toml::table* gt = r.table("grid")) {
        TomlReader gr(*gt, "grid");
        sc.grid.enabled = true;
        gr("case", sc.grid.case_file);
        gr("step_s", sc.grid.options.step_s);
        gr("frequency_hz", sc.grid.options.frequency_hz);
        gr("load_damping", sc.grid.options.load_damping);
        if (sc.grid.case_file.empty()) gr.refuse("case violates [grid] names a MATPOWER case file");
        const auto machines = gr.array_of_tables("machine");
        for (std::size_t i = 0; i < machines.size(); ++i) {
            TomlReader mr(*machines[i], index_path("grid", "machine", i));
            MachineSpecToml m;
            mr("name", m.name);
            visit_machine(mr, m.params);
            mr.finish();
            check(mr, m.params);
            sc.grid.machines.push_back(m);
        }
        const auto areas = gr.array_of_tables("area");
        for (std::size_t i = 0; i < areas.size(); ++i) {
            TomlReader ar(*areas[i], index_path("grid", "area", i));
            AreaSpec a;
            std::int64_t number = 1;
            ar("number", number);
            ar("name", a.name);
            a.number = static_cast<int>(number);
            if (!is_identifier(a.name))
                ar.refuse("name = '" + a.name +
                          "' violates a name of 1-32 characters from [a-z0-9_]");
            ar.finish();
            sc.grid.areas.push_back(a);
        }
        gr.finish();
        check(gr, sc.grid.options);
    }
    if (sc.controller != "reference" && !sc.grid.enabled)
        r.refuse("controller = '" + sc.controller + "' violates droop and agc need a [grid]");
    if (sc.controller == "reference" && sc.grid.enabled)
        r.refuse("controller = 'reference' violates a scenario with a [grid] uses droop or agc");
    if (const toml::table* at = r.table("agc")) {
        TomlReader ar(*at, "agc");
        ar("period_s", sc.agc.period_s);
        const auto areas = ar.array_of_tables("area");
        for (std::size_t i = 0; i < areas.size(); ++i) {
            const std::string path = index_path("agc", "area", i);
            TomlReader aa(*areas[i], path);
            control::AreaAgcOptions o;
            aa("name", o.area);
            visit_area_agc(aa, o);
            const auto parts = aa.array_of_tables("participant");
            for (std::size_t j = 0; j < parts.size(); ++j) {
                TomlReader pr(*parts[j], index_path(path, "participant", j));
                control::AgcParticipant p;
                std::int64_t tier = 1;
                visit_participant(pr, p);
                pr("tier", tier);
                p.tier = static_cast<int>(tier);
                pr.finish();
                check(pr, p);
                o.participants.push_back(p);
            }
            aa.finish();
            check(aa, o);
            sc.agc.areas.push_back(o);
        }
        ar.finish();
        const double period_s = sc.agc.period_s, step_s = sc.grid.options.step_s;
        std::string why;
        auto valid = [&] {
            PG_CHECK_OPTION(&why, period_s,
                            core::steps_per(core::SimTime::from_seconds(period_s),
                                            core::SimTime::from_seconds(step_s)) > 0);
            return true;
        };
        if (!valid()) ar.refuse(why + " (a whole number of grid steps)");
    }
    if (sc.controller == "agc" && sc.agc.areas.empty())
        r.refuse("controller = 'agc' violates agc needs at least one [[agc.area]]");
    if (const toml::table* mt = r.table("mpc")) {
        TomlReader mr(*mt, "mpc");
        mr("area", sc.mpc.area);
        visit_mpc(mr, sc.mpc.options);
        std::int64_t horizon = sc.mpc.options.horizon_steps,
                     rounds = sc.mpc.options.max_lazy_rounds,
                     iterations = sc.mpc.options.qp.max_iterations;
        mr("horizon_steps", horizon);
        mr("max_lazy_rounds", rounds);
        mr("max_iterations", iterations);
        auto to_int = [&](std::int64_t v, const char* key) {
            if (v < -1000000 || v > 1000000)
                mr.refuse(std::string(key) + " = " + std::to_string(v) +
                          " violates |value| <= 1e6");
            return static_cast<int>(v);
        };
        sc.mpc.options.horizon_steps = to_int(horizon, "horizon_steps");
        sc.mpc.options.max_lazy_rounds = to_int(rounds, "max_lazy_rounds");
        sc.mpc.options.qp.max_iterations = to_int(iterations, "max_iterations");
        mr("fleet_limit_fraction", sc.mpc.fleet_limit_fraction);
        if (!(sc.mpc.fleet_limit_fraction > 0.0 && sc.mpc.fleet_limit_fraction <= 1.0))
            mr.refuse("fleet_limit_fraction = " + std::to_string(sc.mpc.fleet_limit_fraction) +
                      " violates 0 < fleet_limit_fraction <= 1");
        mr("backend", sc.mpc.backend);
        if (sc.mpc.backend != "ipm" && sc.mpc.backend != "ipopt")
            mr.refuse("backend = '" + sc.mpc.backend + "' violates backend is one of: ipm, ipopt");
        sc.mpc.options.backend = control::parse_qp_backend(sc.mpc.backend);
        if (const toml::table* ct = mr.table("deviation_cost")) {
            TomlReader cr(*ct, "mpc.deviation_cost");
            for (const auto& [key, node] : *ct) {
                double c = 0.0;
                const std::string name(key.str());
                cr(name.c_str(), c);
                if (!(c > 0.0) || !std::isfinite(c))
                    cr.refuse(name + " = " + std::to_string(c) + " violates deviation_cost > 0");
                sc.mpc.deviation_cost.emplace_back(name, c);
            }
            cr.finish();
        }
        mr.finish();
        check(mr, sc.mpc.options);
        if (sc.mpc.area.empty()) mr.refuse("area violates [mpc] names the area it controls");
    }
    if (sc.controller == "mpc" && sc.mpc.area.empty())
        r.refuse("controller = 'mpc' violates mpc needs an [mpc] table with its area");
    const auto events = r.array_of_tables("event");
    for (std::size_t i = 0; i < events.size(); ++i) {
        TomlReader er(*events[i], index_path("", "event", i).substr(1));
        EventSpec e;
        er("t_s", e.t_s);
        er("kind", e.kind);
        er("area", e.area);
        std::vector<double> buses;
        er("buses", buses);
        e.buses = to_ints(er, "buses", buses);
        er("delta_mw", e.delta_mw);
        er("unit", e.unit);
        er("branch", e.branch);
        er.finish();
        if (!sc.grid.enabled) er.refuse("kind violates events need a [grid]");
        if (e.kind != "load_step" && e.kind != "machine_trip" && e.kind != "branch_trip")
            er.refuse("kind = '" + e.kind +
                      "' violates kind is one of: load_step, machine_trip, branch_trip");
        const double t_s = e.t_s, step_s = sc.grid.options.step_s, duration_s = sc.duration_s;
        std::string why;
        auto valid = [&] {
            PG_CHECK_OPTION(
                &why, t_s,
                t_s >= 0.0 && t_s < duration_s && core::is_whole_us(t_s) &&
                    core::SimTime::from_seconds(t_s).us % core::SimTime::from_seconds(step_s).us ==
                        0);
            return true;
        };
        if (!valid()) er.refuse(why + " (inside the run, on a grid step)");
        if (e.kind == "load_step" && e.area.empty() == e.buses.empty())
            er.refuse("area violates a load_step names either an area or buses");
        if (e.kind == "machine_trip" && e.unit.empty())
            er.refuse("unit violates a machine_trip names its unit");
        if (e.kind == "branch_trip" && e.branch < 1)
            er.refuse("branch violates a branch_trip names a row >= 1");
        sc.events.push_back(e);
    }
    const double unit_step_s = sc.grid.enabled ? sc.grid.options.step_s : sc.device_step_s;
    for (std::size_t i = 0; i < sc.vpps.size(); ++i) {
        auto& v = sc.vpps[i];
        v.battery.step_s = unit_step_s;
        if (sc.grid.enabled && v.buses.empty())
            throw ConfigError(sc.source.string() + ": vpp[" + std::to_string(i) +
                              "].buses violates a VPP on a grid names its buses");
    }
}

Scenario read_scenario(toml::table& root,
                       const std::filesystem::path& source,
                       const std::vector<std::string>& overrides) {
    for (const auto& o : overrides) apply_override(root, o);
    Scenario sc;
    sc.source = source;
    sc.overrides = overrides;
    TomlReader r(root, "");
    std::int64_t seed = 1;
    r("name", sc.name);
    r("seed", seed);
    r("duration_s", sc.duration_s);
    r("device_step_s", sc.device_step_s);
    r("start_hour", sc.start_hour);
    sc.record_period_s = sc.device_step_s;
    r("record_period_s", sc.record_period_s);
    if (seed < 0) r.refuse("seed = " + std::to_string(seed) + " violates seed >= 0");
    sc.seed = static_cast<std::uint64_t>(seed);
    {
        std::string why;
        const double duration_s = sc.duration_s, device_step_s = sc.device_step_s;
        const double start_hour = sc.start_hour, record_period_s = sc.record_period_s;
        auto validate = [&]() {
            PG_CHECK_OPTION(&why, duration_s, duration_s > 0.0 && duration_s <= 30 * 86400.0);
            PG_CHECK_OPTION(&why, device_step_s,
                            core::is_whole_us(device_step_s) && device_step_s <= 3600.0);
            PG_CHECK_OPTION(&why, start_hour, start_hour >= 0.0 && start_hour < 24.0);
            PG_CHECK_OPTION(&why, record_period_s,
                            core::steps_per(core::SimTime::from_seconds(record_period_s),
                                            core::SimTime::from_seconds(device_step_s)) > 0);
            PG_CHECK_OPTION(&why, duration_s,
                            core::steps_per(core::SimTime::from_seconds(duration_s),
                                            core::SimTime::from_seconds(device_step_s)) > 0);
            return true;
        };
        if (!validate()) r.refuse(why);
    }
    if (sc.name.empty() || sc.name.size() > 64 || sc.name.find_first_of("/\\") != std::string::npos)
        r.refuse("name = '" + sc.name + "' violates 1-64 characters, no path separators");
    const auto vpps = r.array_of_tables("vpp");
    if (vpps.empty() && !root.contains("grid"))
        r.refuse("vpp = [] violates a scenario without a [grid] has at least one [[vpp]]");
    std::set<std::string> names;
    for (std::size_t i = 0; i < vpps.size(); ++i) {
        VppSpec v = read_vpp(*vpps[i], "vpp[" + std::to_string(i) + "]", sc);
        if (!names.insert(v.name).second)
            throw ConfigError(where(vpps[i]->source()) + ": vpp[" + std::to_string(i) +
                              "].name = '" + v.name + "' violates VPP names are unique");
        sc.vpps.push_back(std::move(v));
    }
    read_grid_parts(r, sc);
    r.finish();
    return sc;
}

toml::table parse_text(const std::string& text, const std::string& name) {
    try {
        return toml::parse(text, name);
    } catch (const toml::parse_error& e) {
        throw ConfigError(where(e.source()) + ": malformed TOML: " + std::string(e.description()));
    }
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
    std::ifstream in(file, std::ios::binary);
    if (!in) {
        std::error_code ec;
        if (!std::filesystem::exists(file, ec))
            throw core::IoError(file.string() + ": no such scenario file");
        throw core::IoError(file.string() + ": cannot read the scenario file");
    }
    std::ostringstream os;
    os << in.rdbuf();
    toml::table root = parse_text(os.str(), file.string());
    return read_scenario(root, file, overrides);
}

std::string resolved_toml(const Scenario& sc) {
    toml::table root;
    TomlWriter w(root);
    w("name", sc.name);
    w("seed", static_cast<std::int64_t>(sc.seed));
    w("duration_s", sc.duration_s);
    w("device_step_s", sc.device_step_s);
    w("start_hour", sc.start_hour);
    w("record_period_s", sc.record_period_s);
    w("controller", sc.controller);
    auto ints = [](const std::vector<int>& v) {
        std::vector<double> d(v.begin(), v.end());
        return d;
    };
    if (sc.grid.enabled) {
        toml::table g;
        TomlWriter gw(g);
        gw("case", sc.grid.case_file);
        gw("step_s", sc.grid.options.step_s);
        gw("frequency_hz", sc.grid.options.frequency_hz);
        gw("load_damping", sc.grid.options.load_damping);
        toml::array machines;
        for (const auto& m : sc.grid.machines) {
            toml::table mt;
            TomlWriter mw(mt);
            mw("name", m.name);
            visit_machine(mw, m.params);
            machines.push_back(std::move(mt));
        }
        if (!machines.empty()) g.insert("machine", std::move(machines));
        toml::array areas;
        for (const auto& a : sc.grid.areas) {
            toml::table at;
            at.insert("number", static_cast<std::int64_t>(a.number));
            at.insert("name", a.name);
            areas.push_back(std::move(at));
        }
        if (!areas.empty()) g.insert("area", std::move(areas));
        root.insert("grid", std::move(g));
    }
    if (!sc.agc.areas.empty()) {
        toml::table a;
        a.insert("period_s", sc.agc.period_s);
        toml::array areas;
        for (const auto& o : sc.agc.areas) {
            toml::table at;
            TomlWriter aw(at);
            aw("name", o.area);
            visit_area_agc(aw, o);
            toml::array parts;
            for (const auto& p : o.participants) {
                toml::table pt;
                TomlWriter pw(pt);
                visit_participant(pw, p);
                pt.insert("tier", static_cast<std::int64_t>(p.tier));
                parts.push_back(std::move(pt));
            }
            at.insert("participant", std::move(parts));
            areas.push_back(std::move(at));
        }
        a.insert("area", std::move(areas));
        root.insert("agc", std::move(a));
    }
    if (!sc.mpc.area.empty()) {
        toml::table m;
        TomlWriter mw(m);
        mw("area", sc.mpc.area);
        visit_mpc(mw, sc.mpc.options);
        mw("horizon_steps", static_cast<std::int64_t>(sc.mpc.options.horizon_steps));
        mw("max_lazy_rounds", static_cast<std::int64_t>(sc.mpc.options.max_lazy_rounds));
        mw("max_iterations", static_cast<std::int64_t>(sc.mpc.options.qp.max_iterations));
        mw("backend", sc.mpc.backend);
        mw("fleet_limit_fraction", sc.mpc.fleet_limit_fraction);
        if (!sc.mpc.deviation_cost.empty()) {
            toml::table c;
            for (const auto& [name, v] : sc.mpc.deviation_cost) c.insert(name, v);
            m.insert("deviation_cost", std::move(c));
        }
        root.insert("mpc", std::move(m));
    }
    if (!sc.events.empty()) {
        toml::array events;
        for (const auto& e : sc.events) {
            toml::table et;
            TomlWriter ew(et);
            ew("t_s", e.t_s);
            ew("kind", e.kind);
            ew("area", e.area);
            ew("buses", ints(e.buses));
            ew("delta_mw", e.delta_mw);
            ew("unit", e.unit);
            ew("branch", e.branch);
            events.push_back(std::move(et));
        }
        root.insert("event", std::move(events));
    }
    toml::array vpps;
    for (const auto& v : sc.vpps) {
        toml::table t;
        TomlWriter tw(t);
        tw("name", v.name);
        tw("kind", v.kind);
        tw("buses", ints(v.buses));
        if (v.kind == "battery") {
            visit_grid_battery(tw, v.battery);
            vpps.push_back(std::move(t));
            continue;
        }
        tw("offer_mw", v.vpp.offer_mw);
        tw("burn_in_h", v.vpp.fleet.burn_in_h);
        tw("burn_in_mode",
           std::string(v.vpp.burn_in_coordinated ? "coordinated" : "uncoordinated"));
        tw("draw_profile", v.vpp.fleet.draw_profile);
        toml::table c;
        TomlWriter cw(c);
        cw("rule", std::string(pem::to_string(v.vpp.coordinator.rule)));
        cw("max_grants_per_step", v.vpp.coordinator.max_grants_per_step);
        cw("max_ramp_mw_per_s", v.vpp.coordinator.max_ramp_mw_per_s);
        t.insert("coordinator", std::move(c));
        toml::table p;
        TomlWriter pw(p);
        visit_pem(pw, v.vpp.fleet.pem);
        t.insert("pem", std::move(p));
        toml::array devices;
        for (const auto& g : v.vpp.fleet.water_heaters) {
            toml::table d;
            TomlWriter dw(d);
            dw("type", std::string("water_heater"));
            visit_water_heater(dw, g);
            devices.push_back(std::move(d));
        }
        for (const auto& g : v.vpp.fleet.batteries) {
            toml::table d;
            TomlWriter dw(d);
            dw("type", std::string("battery"));
            visit_battery(dw, g);
            devices.push_back(std::move(d));
        }
        t.insert("devices", std::move(devices));
        toml::table ref;
        TomlWriter rw(ref);
        visit_reference(rw, v.reference);
        t.insert("reference", std::move(ref));
        vpps.push_back(std::move(t));
    }
    root.insert("vpp", std::move(vpps));
    std::ostringstream os;
    os << "# Every value used by the run of '" << sc.name << "' (from " << sc.source.string();
    for (const auto& o : sc.overrides) os << ", --set " << o;
    os << ").\n" << root << "\n";
    return os.str();
}

}  // namespace packetgrid::sim
