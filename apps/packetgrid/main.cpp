// SPDX-License-Identifier: MIT
// packetgrid: the one command-line tool. `packetgrid --help` lists the subcommands.

#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli_options.hpp"
#include "credential_commands.hpp"
#include "net_commands.hpp"
#include "packetgrid/control/dc_opf.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/version.hpp"
#include "packetgrid/grid/matpower_reader.hpp"
#include "packetgrid/grid/power_flow.hpp"
#include "packetgrid/grid/synthetic_case.hpp"
#include "packetgrid/hil/grid_side.hpp"
#include "packetgrid/net/credentials.hpp"
#include "packetgrid/report/figures.hpp"
#include "packetgrid/report/run_figures.hpp"
#include "packetgrid/sim/csv_reader.hpp"
#include "packetgrid/sim/csv_writer.hpp"
#include "packetgrid/sim/engine.hpp"
#include "tds_command.hpp"

namespace {

namespace pg = packetgrid;

struct RunArgs {
    std::string scenario;
    std::string out;
    std::vector<std::string> overrides;
    unsigned threads = 0;
    bool quiet = false;
    bool no_figures = false;
    packetgrid::hil::GridSideOptions grid_side;
};

// SIGINT or SIGTERM (hil stopping its grid process) ends a run at its next step, so the
// staged outputs are removed rather than left half-written.
std::atomic<bool> g_stop{false};
void on_stop_signal(int) {
    g_stop = true;
}

int run_command(const RunArgs& a) {
    const pg::sim::Scenario sc = pg::sim::load_scenario(a.scenario, a.overrides);
    pg::sim::OutputDir out(a.out);
    pg::sim::RunOptions opts;
    opts.threads = a.threads;
    opts.progress = !a.quiet;
    opts.stop = &g_stop;
    std::signal(SIGINT, on_stop_signal);
    std::signal(SIGTERM, on_stop_signal);
    // The HIL grid process: fleet VPPs over the network, optional real-time pacing. Its
    // credential comes from the environment, never the command line (docs/security.md).
    pg::hil::GridSideOptions side = a.grid_side;
    side.grid_token = pg::net::token_from_environment(pg::net::Role::kGrid);
    pg::hil::GridSide grid_side(side, sc, opts);
    const auto result = pg::sim::run_scenario(sc, out, opts);
    if (!a.no_figures) pg::report::write_run_figures(sc, result.summary, result.timeseries, out);
    out.commit();
    if (!a.quiet) {
        fmt::print(stderr, "[{}] done in {:.2f} s; outputs in {}\n", sc.name,
                   result.summary["wall_s"].get<double>(), a.out);
        for (const auto& v : sc.vpps) {
            const auto& j = result.summary["vpp"][v.name];
            fmt::print(
                "vpp {}: tracking RMSE {:.4f} MW, SoC {:.3f}..{:.3f}, QoS violations {}, "
                "opt-out fraction {:.4f}\n",
                v.name, j["tracking_rmse_mw"].get<double>(), j["soc_min"].get<double>(),
                j["soc_max"].get<double>(), j["qos_violations"].get<long long>(),
                j["optout_fraction"].get<double>());
        }
    }
    return 0;
}

struct PfArgs {
    std::string case_file;
    std::string out;
    bool ac = false;
};

int pf_command(const PfArgs& a) {
    const pg::grid::Case c = pg::grid::read_matpower(a.case_file);
    std::vector<double> vm(c.buses.size(), 1.0), va, pf;
    if (a.ac) {
        const auto r = pg::grid::solve_ac_power_flow(c);
        if (!r.converged)
            throw pg::core::SolverError(fmt::format(
                "{}: AC power flow did not converge ({} iterations, mismatch {:.3g} pu)",
                a.case_file, r.iterations, r.max_mismatch_pu));
        vm = r.vm_pu, va = r.va_deg, pf = r.pf_mw;
        fmt::print(stderr, "{}: AC power flow converged in {} iterations (mismatch {:.2g} pu)\n",
                   c.name, r.iterations, r.max_mismatch_pu);
    } else {
        const auto r = pg::grid::solve_dc_power_flow(c);
        va = r.va_deg, pf = r.pf_mw;
    }
    pg::sim::OutputDir out(a.out);
    {
        pg::sim::CsvWriter bus(out.stage("bus.csv"), {{"bus", -1}, {"vm_pu", 9}, {"va_deg", 9}});
        for (std::size_t i = 0; i < c.buses.size(); ++i)
            bus.write_row({double(c.buses[i].number), vm[i], va[i]});
        bus.close();
        pg::sim::CsvWriter br(out.stage("branch.csv"),
                              {{"f_bus", -1}, {"t_bus", -1}, {"pf_mw", 9}});
        for (std::size_t l = 0; l < c.branches.size(); ++l)
            br.write_row({double(c.branches[l].f_bus), double(c.branches[l].t_bus), pf[l]});
        br.close();
    }
    out.commit();
    return 0;
}

struct OpfArgs {
    std::string case_file;
    std::string out;
};

// DC OPF: gen.csv (bus, pg_mw) and summary.json (objective in $/h).
int opf_command(const OpfArgs& a) {
    const pg::grid::Case c = pg::grid::read_matpower(a.case_file);
    const auto r = pg::control::solve_dc_opf(c);
    if (r.status != pg::control::QpStatus::kSolved)
        throw pg::core::SolverError(fmt::format("{}: DC OPF not solved: {} after {} iterations",
                                                a.case_file, pg::control::to_string(r.status),
                                                r.iterations));
    pg::sim::OutputDir out(a.out);
    {
        pg::sim::CsvWriter gen(out.stage("gen.csv"), {{"bus", -1}, {"pg_mw", 9}});
        for (std::size_t g = 0; g < c.generators.size(); ++g)
            gen.write_row({double(c.generators[g].bus), r.pg_mw[g]});
        gen.close();
    }
    nlohmann::ordered_json s;
    s["case"] = c.name;
    s["objective"] = r.objective;
    s["iterations"] = r.iterations;
    out.write_json("summary.json", s);
    out.commit();
    fmt::print(stderr, "{}: DC OPF objective {:.6f} $/h ({} iterations)\n", c.name, r.objective,
               r.iterations);
    return 0;
}

struct SynthArgs {
    std::uint64_t seed = 161;
    std::string out;
};

// Writes next to the target and renames, so a failure never leaves half a case file.
int synth_command(const SynthArgs& a) {
    pg::grid::SyntheticCaseOptions o;
    o.seed = a.seed;
    const auto sc = pg::grid::make_synthetic_case(o);
    const std::filesystem::path out(a.out);
    const std::string function_name = out.stem().string();
    const std::string text = pg::grid::to_matpower(sc.grid, function_name, sc.description);
    const std::filesystem::path tmp = out.string() + ".tmp";
    {
        std::ofstream f(tmp, std::ios::binary);
        if (!(f << text)) throw pg::core::IoError(tmp.string() + ": cannot write");
    }
    std::filesystem::rename(tmp, out);
    fmt::print(stderr, "{}\nwritten to {}\n", sc.description, a.out);
    return 0;
}

// One run's figures for the comparison table, from its summary.json and timeseries.csv.
nlohmann::ordered_json comparison_row(const std::filesystem::path& dir) {
    std::ifstream in(dir / "summary.json");
    const auto s = nlohmann::json::parse(in);
    double t_step = 0.0;
    for (const auto& e : s["events"])
        if (e["kind"] == pg::sim::to_string(pg::sim::EventKind::kLoadStep)) {
            t_step = e["t_s"].get<double>();
            break;
        }
    // Largest |f - f0| after the step and after minute 30, from the time series.
    const auto ts = pg::sim::read_csv_columns(dir / "timeseries.csv");
    const auto& t = ts.at("t_s");
    const auto& f = ts.at("f_coi_hz");
    const double f0 =
        pg::sim::load_scenario(dir / "scenario.resolved.toml").grid.options.frequency_hz;
    double after_step = 0.0, after_30 = 0.0;
    for (std::size_t i = 0; i < t.size(); ++i) {
        const double dev = std::abs(f[i] - f0);
        if (t[i] > t_step) after_step = std::max(after_step, dev);
        if (t[i] > 1800.0) after_30 = std::max(after_30, dev);
    }
    nlohmann::ordered_json r;
    r["controller"] = s["controller"];
    r["grid_model"] = s.value("grid_model", "dc");
    for (const auto& [name, v] : s["vpp"].items()) {
        r["first_saturation_s"][name] = v["first_saturation_s"];
        // When the VPP's reference first comes down (0.5 MW below its running peak, from
        // minute 4): the MPC's turn-down; for AGC, its saturation.
        const auto& ref = ts.at("vpp_" + name + "_p_ref_mw");
        double peak = 0.0;
        r["turn_down_s"][name] = nullptr;
        for (std::size_t i = 0; i < t.size(); ++i) {
            if (t[i] < 240.0) continue;
            peak = std::max(peak, ref[i]);
            if (ref[i] < peak - 0.5) {
                r["turn_down_s"][name] = t[i];
                break;
            }
        }
    }
    r["vm_min_pu"] = s.contains("voltage") ? s["voltage"]["vm_min_pu"] : nlohmann::json();
    r["vm_max_pu"] = s.contains("voltage") ? s["voltage"]["vm_max_pu"] : nlohmann::json();
    r["max_abs_df_after_step_hz"] = after_step;
    r["max_abs_df_after_30_min_hz"] = after_30;
    for (const auto& [name, a] : s["ace"].items()) r["ace_rms_mw"][name] = a["rms_mw"];
    double cost = 0.0;
    for (const auto& [name, g] : s["generators"].items()) cost += g["deviation_cost"].get<double>();
    r["generator_deviation_cost"] = cost;
    r["mpc_solve_ms_median"] = s.contains("mpc") ? s["mpc"]["solve_ms_median"] : nlohmann::json();
    r["mpc_solve_ms_max"] = s.contains("mpc") ? s["mpc"]["solve_ms_max"] : nlohmann::json();
    return r;
}

std::string cell(const nlohmann::ordered_json& v, const char* format, const char* null_text) {
    if (v.is_null()) return null_text;
    if (v.is_number()) return fmt::format(fmt::runtime(format), v.get<double>());
    return v.dump();
}

struct DemoArgs {
    std::string out;
    std::string scenarios;
    unsigned threads = 0;
    bool quiet = false;
};

// The paper's two experiments side by side (docs/design.md, "Outputs").
int demo_command(const DemoArgs& a) {
    namespace fs = std::filesystem;
    fs::path dir = a.scenarios;
    if (dir.empty())
        dir = fs::exists("scenarios/paper-agc.toml") ? fs::path("scenarios")
                                                     : fs::path(PACKETGRID_SOURCE_DIR "/scenarios");
    // Each experiment on the DC grid (the paper's frequency model) and on the AC phasor grid.
    nlohmann::ordered_json rows;
    const std::vector<std::string> runs = {"paper-agc", "paper-mpc", "paper-agc-ac",
                                           "paper-mpc-ac"};
    for (const std::string& name : runs) {
        const bool ac = name.size() > 3 && name.substr(name.size() - 3) == "-ac";
        RunArgs r;
        r.scenario = (dir / (name.substr(0, 9) + ".toml")).string();
        r.out = (fs::path(a.out) / name).string();
        r.threads = a.threads;
        r.quiet = a.quiet;
        if (ac) r.overrides.push_back("grid.model=ac");
        run_command(r);
        rows[name] = comparison_row(r.out);
    }
    const auto& agc = rows["paper-agc"];
    std::string md = "# packetgrid demo: AGC against the energy-aware MPC\n\n";
    md +=
        "The paper's two experiments on the same system, fleet, seed and 50 MW load drop at "
        "t = 3 min (scenarios/paper-agc.toml, scenarios/paper-mpc.toml). Figures: "
        "comparison.png (the two runs overlaid panel by panel), paper-agc/paper_panels.png and "
        "paper-mpc/paper_panels.png (each run's four panels, the paper's Figs. 4 and 5). The "
        "two AC columns run the same scenarios with grid.model = \"ac\": the transmission grid "
        "in phasor dynamics, GENROU machines with exciters and governors (docs/dynamics.md).\n\n";
    md +=
        "| figure | AGC | MPC | AGC (AC grid) | MPC (AC grid) |\n| --- | --- | --- | --- | --- |\n";
    // One table row from a key path of each run's comparison row.
    auto row = [&](const std::string& label, const std::vector<std::string>& path,
                   const char* f = "{:.4g}", const char* null_text = "never") {
        md += "| " + label;
        for (const std::string& name : runs) {
            const nlohmann::ordered_json* v = &rows[name];
            for (const std::string& k : path) v = &(*v)[k];
            md += " | " + cell(*v, f, null_text);
        }
        md += " |\n";
    };
    for (const auto& [vpp, _] : agc["first_saturation_s"].items()) {
        row(fmt::format("VPP `{}` first saturation, s", vpp), {"first_saturation_s", vpp},
            "{:.1f}");
        row(fmt::format("VPP `{}` reference first comes down, s", vpp), {"turn_down_s", vpp},
            "{:.1f}");
    }
    row("largest abs(f - f0) after the load step, Hz", {"max_abs_df_after_step_hz"});
    row("largest abs(f - f0) after minute 30, Hz", {"max_abs_df_after_30_min_hz"});
    for (const auto& [area, _] : agc["ace_rms_mw"].items())
        row(fmt::format("ACE RMS, area `{}`, MW", area), {"ace_rms_mw", area});
    row("generator deviation cost, $ (sum c_G (P - P0)^2 dt)", {"generator_deviation_cost"});
    row("lowest bus voltage, pu", {"vm_min_pu"}, "{:.4f}", "n/a (DC)");
    row("highest bus voltage, pu", {"vm_max_pu"}, "{:.4f}", "n/a (DC)");
    row("MPC solve time, median, ms", {"mpc_solve_ms_median"}, "{:.3g}", "n/a");
    row("MPC solve time, max, ms", {"mpc_solve_ms_max"}, "{:.3g}", "n/a");
    md +=
        "\n\"never\" means the VPP did not saturate during the run; solve times are wall "
        "clock, the only values that differ between two runs.\n";
    pg::sim::OutputDir out(a.out);
    if (pg::report::gnuplot_available()) {
        const pg::sim::Scenario sc = pg::sim::load_scenario(dir / "paper-mpc.toml");
        pg::report::ComparisonPanels panels;
        panels.title = "paper-agc against paper-mpc (same system, fleet, seed and load drop)";
        for (const auto& v : sc.vpps)
            (v.kind == pg::sim::VppKind::kBattery ? panels.battery : panels.pem) = v.name;
        std::string err;
        if (!pg::report::write_comparison_figure(
                {{"AGC", fs::path(a.out) / "paper-agc" / "timeseries.csv"},
                 {"MPC", fs::path(a.out) / "paper-mpc" / "timeseries.csv"}},
                panels, out.stage("comparison.png"), &err))
            fmt::print(stderr, "warning: figure comparison.png not written: {}\n", err);
    }
    out.write_json("comparison.json", rows);
    out.write_text("comparison.md", md);
    out.commit();
    if (!a.quiet) fmt::print("{}", md);
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"packetgrid: packetized energy management, VPPs and grid frequency control"};
    app.require_subcommand(1);
    app.set_version_flag("--version", std::string("packetgrid ") + pg::core::kVersion);

    RunArgs run;
    auto* run_cmd = app.add_subcommand("run", "Run a scenario and write its outputs");
    run_cmd->add_option("scenario", run.scenario, "Scenario file (TOML)")->required();
    run_cmd->add_option("--out", run.out, "Output folder (created if missing)")->required();
    run_cmd->add_option("--set", run.overrides, "Override a scenario key: key=value (repeatable)");
    run_cmd->add_option("--threads", run.threads,
                        "Worker threads (0 = all cores); results do not depend on it");
    run_cmd->add_flag("--quiet,-q", run.quiet, "No progress output");
    run_cmd->add_flag("--no-figures", run.no_figures, "Write the numbers only (no PNG figures)");
    run_cmd->add_option("--vpp-server", run.grid_side.vpp_server,
                        "HIL: the fleet VPPs are run by the VPP server at ws[s]://host:port (its "
                        "/ws/grid; the grid credential from PACKETGRID_GRID_TOKEN)");
    run_cmd->add_option("--tls-ca", run.grid_side.ca_file,
                        "HIL over wss: the CA certificate the server's must chain to");
    add_speed_option(*run_cmd, run.grid_side.speed,
                     "Pace the grid at this multiple of real time (default: as fast as it runs)");

    PfArgs pf;
    auto* pf_cmd = app.add_subcommand("pf", "Solve a power flow of a MATPOWER case");
    pf_cmd->add_option("case", pf.case_file, "MATPOWER case file (.m)")->required();
    pf_cmd->add_option("--out", pf.out, "Output folder: bus.csv and branch.csv")->required();
    pf_cmd->add_flag("--ac", pf.ac, "AC Newton-Raphson power flow (default: DC)");

    SynthArgs synth;
    auto* case_cmd = app.add_subcommand("case", "Make case files");
    case_cmd->require_subcommand(1);
    auto* synth_cmd =
        case_cmd->add_subcommand("synth", "Generate the synthetic 161-bus two-area system");
    synth_cmd->add_option("--seed", synth.seed, "Seed of the generator (default 161)");
    synth_cmd->add_option("--out", synth.out, "Case file to write (.m)")->required();

    OpfArgs opf;
    auto* opf_cmd = app.add_subcommand("opf", "Solve a DC optimal power flow of a MATPOWER case");
    opf_cmd->add_option("case", opf.case_file, "MATPOWER case file (.m)")->required();
    opf_cmd->add_option("--out", opf.out, "Output folder: gen.csv and summary.json")->required();

    DemoArgs demo;
    auto* demo_cmd = app.add_subcommand(
        "demo", "Run paper-agc and paper-mpc and write a side-by-side comparison");
    demo_cmd->add_option("--out", demo.out, "Output folder (created if missing)")->required();
    demo_cmd->add_option("--scenarios", demo.scenarios,
                         "Folder with paper-agc.toml and paper-mpc.toml (default: ./scenarios)");
    demo_cmd->add_option("--threads", demo.threads, "Worker threads (0 = all cores)");
    demo_cmd->add_flag("--quiet,-q", demo.quiet, "No progress output");

    auto* keys_cmd = app.add_subcommand(
        "scenario-keys", "Print the key tables of docs/scenario.md (from the field lists)");
    bool output_tables = false;
    keys_cmd->add_flag("--outputs", output_tables,
                       "Print its output tables instead (the VPP report, summary.json per VPP)");

    TdsArgs tds;
    add_tds_command(app, tds);
    NetArgs net;
    add_net_commands(app, net);
    HilArgs hil;
    add_hil_commands(app, hil);
    CredentialArgs creds;
    add_credential_commands(app, creds);

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        // Bad arguments exit 2, like a bad scenario; --help and --version exit 0.
        return app.exit(e) == 0 ? 0 : 2;
    }
    try {
        if (*run_cmd) return run_command(run);
        if (*pf_cmd) return pf_command(pf);
        if (*synth_cmd) return synth_command(synth);
        if (*demo_cmd) return demo_command(demo);
        if (*net.server_cmd) return run_vpp_server(net);
        if (*net.aggregator_cmd) return run_aggregator(net);
        if (*net.emulate_cmd) return run_emulate(net);
        if (*hil.hil_cmd) return run_hil(hil);
        if (*hil.bridge_cmd) return run_bridge_command(hil);
        if (*opf_cmd) return opf_command(opf);
        if (*tds.cmd) return run_tds(tds);
        if (credential_command_chosen(creds)) return run_credential_command(creds);
        if (*keys_cmd) {
            fmt::print("{}", output_tables ? pg::sim::output_field_tables()
                                           : pg::sim::scenario_key_tables());
            return 0;
        }
    } catch (const pg::core::ConfigError& e) {
        fmt::print(stderr, "error: {}\n", e.what());
        return 2;
    } catch (const pg::core::Interrupted& e) {
        fmt::print(stderr, "{}\n", e.what());
        return 130;
    } catch (const pg::core::Error& e) {
        fmt::print(stderr, "error: {}\n", e.what());
        return 1;
    } catch (const std::exception& e) {
        fmt::print(stderr, "error: {}\n", e.what());
        return 1;
    }
    return 0;
}
