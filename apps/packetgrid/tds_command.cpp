// SPDX-License-Identifier: MIT
#include "tds_command.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/grid/psse_raw_reader.hpp"
#include "packetgrid/phasor/dynamic_models.hpp"
#include "packetgrid/phasor/dyr_reader.hpp"
#include "packetgrid/phasor/transient_simulation.hpp"
#include "packetgrid/report/figures.hpp"
#include "packetgrid/sim/csv_writer.hpp"
#include "packetgrid/sim/output_dir.hpp"

namespace {

namespace pg = packetgrid;
using pg::phasor::Event;

// The comma-separated fields of an event flag, as numbers or text.
struct FlagFields {
    std::string flag, text;
    std::vector<std::string> parts;

    FlagFields(std::string f, const std::string& t, std::size_t count)
        : flag(std::move(f)), text(t) {
        std::stringstream s(t);
        std::string p;
        while (std::getline(s, p, ',')) parts.push_back(p);
        if (parts.size() != count)
            fail(fmt::format("has {} fields, needs {}", parts.size(), count));
    }
    [[noreturn]] void fail(const std::string& what) const {
        throw pg::core::ConfigError(fmt::format("{} {}: {}", flag, text, what));
    }
    double number(std::size_t k, const char* name) const {
        std::size_t used = 0;
        double v = 0.0;
        try {
            v = std::stod(parts[k], &used);
        } catch (const std::exception&) {
            used = 0;
        }
        if (used != parts[k].size() || !std::isfinite(v))
            fail(fmt::format("{} = '{}' is not a number", name, parts[k]));
        return v;
    }
    // A bus number as an int: checked whole and in range before the conversion, which for
    // 1e300 or 101.5 would be undefined or would silently pick another bus (the probe's
    // UBSan finding 19).
    int bus_number(std::size_t k, const char* name) const {
        const double b = number(k, name);
        if (b != std::floor(b) || b < 1.0 || b > std::numeric_limits<int>::max())
            fail(fmt::format("{} = '{}' must be a whole bus number from 1 to {}", name, parts[k],
                             std::numeric_limits<int>::max()));
        return static_cast<int>(b);
    }
    int bus_row(const pg::grid::Case& c, std::size_t k) const {
        const int row = c.bus_index(bus_number(k, "BUS"));
        if (row < 0) fail(fmt::format("bus {} is not in the case", parts[k]));
        return row;
    }
};

std::string trim_id(std::string s) {
    std::erase(s, ' ');
    std::erase(s, '\'');
    return s;
}

std::vector<Event> parse_events(const TdsArgs& a, const pg::grid::Case& c) {
    std::vector<Event> events;
    for (const std::string& t : a.trip_branch) {
        const FlagFields f("--trip-branch", t, 4);
        const int from = f.bus_number(1, "FROM"), to = f.bus_number(2, "TO");
        const std::string ckt = trim_id(f.parts[3]);
        Event e;
        e.kind = Event::Kind::kTripBranch;
        e.t_s = f.number(0, "T");
        for (std::size_t l = 0; l < c.branches.size(); ++l) {
            const auto& br = c.branches[l];
            if (((br.f_bus == from && br.t_bus == to) || (br.f_bus == to && br.t_bus == from)) &&
                br.circuit == ckt)
                e.branch = static_cast<int>(l);
        }
        if (e.branch < 0)
            f.fail(fmt::format("no branch {}-{} circuit '{}' in the case", from, to, ckt));
        e.label = fmt::format("trip branch {}-{} '{}'", from, to, ckt);
        events.push_back(e);
    }
    for (const std::string& t : a.fault_bus) {
        const FlagFields f("--fault-bus", t, 5);
        Event on;
        on.kind = Event::Kind::kFaultOn;
        on.t_s = f.number(0, "T_ON");
        const double t_off = f.number(1, "T_OFF");
        on.bus = f.bus_row(c, 2);
        on.r_pu = f.number(3, "R_PU");
        on.x_pu = f.number(4, "X_PU");
        if (!(t_off > on.t_s)) f.fail("T_OFF must come after T_ON");
        on.label = fmt::format("fault at bus {} (r = {}, x = {} pu)", f.parts[2], on.r_pu, on.x_pu);
        Event off = on;
        off.kind = Event::Kind::kFaultOff;
        off.t_s = t_off;
        off.label = fmt::format("clear the fault at bus {}", f.parts[2]);
        events.push_back(on);
        events.push_back(off);
    }
    for (const std::string& t : a.trip_gen) {
        const FlagFields f("--trip-gen", t, 3);
        const int bus = f.bus_number(1, "BUS");
        const std::string id = trim_id(f.parts[2]);
        Event e;
        e.kind = Event::Kind::kTripGenerator;
        e.t_s = f.number(0, "T");
        for (std::size_t g = 0; g < c.generators.size(); ++g)
            if (c.generators[g].bus == bus && c.generators[g].id == id &&
                c.generators[g].in_service)
                e.generator = static_cast<int>(g);
        if (e.generator < 0)
            f.fail(fmt::format("no in-service generator at bus {} with id '{}'", bus, id));
        e.label = fmt::format("trip generator {} '{}'", bus, id);
        events.push_back(e);
    }
    for (const std::string& t : a.load_step) {
        const FlagFields f("--load-step", t, 3);
        Event e;
        e.kind = Event::Kind::kLoadStep;
        e.t_s = f.number(0, "T");
        e.bus = f.bus_row(c, 1);
        e.delta_mw = f.number(2, "DELTA_MW");
        e.label = fmt::format("load step of {} MW at bus {}", e.delta_mw, f.parts[1]);
        events.push_back(e);
    }
    for (const Event& e : events)
        if (!(e.t_s > 0.0 && e.t_s < a.tf_s))
            throw pg::core::ConfigError(fmt::format(
                "event '{}' at t = {} s: events must fall inside the run (0 < t < --tf {})",
                e.label, e.t_s, a.tf_s));
    return events;
}

std::string column_stem(const pg::grid::Generator& g) {
    return fmt::format("gen_{}_{}", g.bus, trim_id(g.id));
}

}  // namespace

void add_tds_command(CLI::App& app, TdsArgs& a) {
    a.cmd = app.add_subcommand("tds", "Transient stability (phasor dynamics) of a PSS/E case");
    a.cmd->add_option("case", a.case_file, "Case: PSS/E RAW (v32/33, .raw) or MATPOWER (.m)")
        ->required();
    a.cmd->add_option("dyr", a.dyr_file, "PSS/E DYR file of the machines' dynamic models")
        ->required();
    a.cmd->add_option("--out", a.out, "Output folder: timeseries.csv, summary.json, tds.png")
        ->required();
    a.cmd->add_option("--tf", a.tf_s, "End time, s (default 10)");
    a.cmd->add_option("--step", a.step_s, "Integration step, s (default 1/120)");
    a.cmd->add_option("--trip-branch", a.trip_branch, "T,FROM,TO,CKT: open a branch (repeatable)");
    a.cmd->add_option("--fault-bus", a.fault_bus,
                      "T_ON,T_OFF,BUS,R_PU,X_PU: a shunt fault and its clearing (repeatable)");
    a.cmd->add_option("--trip-gen", a.trip_gen, "T,BUS,ID: trip a machine (repeatable)");
    a.cmd->add_option("--load-step", a.load_step, "T,BUS,DELTA_MW: add load at a bus (repeatable)");
    a.cmd->add_option(
        "--loads", a.loads,
        "Load model in time: z (constant impedance, default) or zip:PZ,PI,PP[,QZ,QI,QP]");
    a.cmd->add_option("--newton-iterations", a.newton_iterations,
                      "Newton iterations allowed per step (default 25)");
    a.cmd->add_option("--newton-tolerance", a.newton_tolerance,
                      "Newton stops when its largest update is below this, pu (default 1e-8)");
    a.cmd->add_flag("--skip-unsupported", a.skip_unsupported,
                    "Skip DYR models that are not supported (with a warning) instead of failing");
    a.cmd->add_flag("--quiet,-q", a.quiet, "No progress output");
}

int run_tds(const TdsArgs& a) {
    const auto wall0 = std::chrono::steady_clock::now();
    std::vector<std::string> warnings;
    double frequency_hz = 60.0;
    const pg::grid::Case c = pg::grid::read_case_file(a.case_file, &warnings, &frequency_hz);
    const pg::phasor::DyrFile dyr = pg::phasor::read_dyr(a.dyr_file);
    pg::phasor::DynamicModelOptions dmo;
    dmo.skip_unsupported = a.skip_unsupported;
    const pg::phasor::DynamicModels models = pg::phasor::bind_dynamic_models(c, dyr, dmo);
    warnings.insert(warnings.end(), models.warnings.begin(), models.warnings.end());
    for (const std::string& w : warnings) fmt::print(stderr, "warning: {}\n", w);
    if (!(a.tf_s > 0.0 && a.tf_s <= 1e6))
        throw pg::core::ConfigError(fmt::format("--tf {} violates 0 < tf <= 1e6", a.tf_s));
    pg::phasor::TransientOptions opt;
    opt.step_s = a.step_s;
    opt.loads = pg::phasor::parse_load_model(a.loads, "--loads");
    opt.max_newton_iterations = a.newton_iterations;
    opt.newton_tolerance = a.newton_tolerance;
    opt.frequency_hz = frequency_hz;
    try {
        opt.validate();
    } catch (const pg::core::ConfigError& e) {
        throw pg::core::ConfigError(fmt::format("tds options: {}", e.what()));
    }
    const std::vector<Event> events = parse_events(a, c);
    pg::phasor::TransientSimulation sim(c, models, opt);
    for (const Event& e : events) sim.add_event(e);

    pg::sim::OutputDir out(a.out);
    std::vector<pg::sim::CsvColumn> cols{{"t_s", 6}};
    std::vector<std::string> stems;
    for (int m = 0; m < sim.machine_count(); ++m) {
        const std::string stem =
            column_stem(c.generators[static_cast<std::size_t>(sim.machine_generator(m))]);
        stems.push_back(stem);
        for (const char* q : {"_delta_deg", "_omega_pu", "_pe_mw", "_pm_mw", "_efd_pu"})
            cols.push_back({stem + q, q[1] == 'o' ? 8 : 6});
    }
    for (const auto& b : c.buses) {
        cols.push_back({fmt::format("bus_{}_vm_pu", b.number), 6});
        cols.push_back({fmt::format("bus_{}_va_deg", b.number), 6});
    }
    const std::filesystem::path csv_path = out.stage("timeseries.csv");
    pg::sim::CsvWriter csv(csv_path, cols);
    std::vector<double> row(cols.size());
    constexpr double kDeg = 180.0 / std::numbers::pi;
    double vmin = 1e9, vmax = 0.0;
    auto sample = [&] {
        std::size_t k = 0;
        row[k++] = sim.time_s();
        for (int m = 0; m < sim.machine_count(); ++m) {
            row[k++] = sim.delta_rad(m) * kDeg;
            row[k++] = sim.omega_pu(m);
            row[k++] = sim.pe_mw(m);
            row[k++] = sim.pm_mw(m);
            row[k++] = sim.efd_pu(m);
        }
        for (int b = 0; b < sim.bus_count(); ++b) {
            row[k++] = sim.vm_pu(b);
            row[k++] = sim.va_rad(b) * kDeg;
            vmin = std::min(vmin, sim.vm_pu(b));
            vmax = std::max(vmax, sim.vm_pu(b));
        }
        csv.write_row(row);
    };
    sample();
    const int chunks = a.quiet ? 1 : 10;
    for (int k = 1; k <= chunks; ++k) {
        sim.advance_to(a.tf_s * k / chunks, sample);
        if (!a.quiet)
            fmt::print(stderr, "tds: t = {:.3f} of {:.3f} s ({} steps, {} Newton iterations)\n",
                       sim.time_s(), a.tf_s, sim.stats().steps, sim.stats().newton_iterations);
    }
    csv.close();
    const double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    const auto& st = sim.stats();
    nlohmann::ordered_json s;
    s["case"] = c.name;
    s["dyr"] = dyr.source.filename().string();
    s["tf_s"] = a.tf_s;
    s["step_s"] = a.step_s;
    s["loads"] = a.loads;
    s["machines"] = sim.machine_count();
    s["buses"] = sim.bus_count();
    s["solver"] = {{"method", "implicit trapezoidal, Newton, KLU"},
                   {"unknowns", st.unknowns},
                   {"jacobian_nonzeros", st.jacobian_nonzeros},
                   {"steps", st.steps},
                   {"newton_iterations", st.newton_iterations},
                   {"jacobian_refreshes", st.jacobian_refreshes},
                   {"limit_changes", st.limit_changes},
                   {"events", st.events},
                   {"wall_time_s", wall_s},
                   {"real_time_factor", a.tf_s / wall_s}};
    nlohmann::ordered_json ev = nlohmann::ordered_json::array();
    for (const Event& e : sim.applied_events()) ev.push_back({{"t_s", e.t_s}, {"event", e.label}});
    s["events"] = ev;
    s["bus_vm_min_pu"] = vmin;
    s["bus_vm_max_pu"] = vmax;
    s["warnings"] = warnings;
    out.write_json("summary.json", s);
    if (pg::report::gnuplot_available()) {
        std::vector<int> buses;
        for (std::size_t b = 0; b < c.buses.size() && buses.size() < 12; ++b)
            buses.push_back(c.buses[b].number);
        std::string err;
        if (!pg::report::write_tds_figure(csv_path, stems, buses, out.stage("tds.png"),
                                          fmt::format("{}: transient stability", c.name), &err))
            fmt::print(stderr, "warning: tds.png not drawn: {}\n", err);
    }
    out.commit();
    if (!a.quiet)
        fmt::print(stderr, "tds: {} s simulated in {:.3f} s ({:.1f}x real time) -> {}\n", a.tf_s,
                   wall_s, a.tf_s / wall_s, a.out);
    return 0;
}
