// SPDX-License-Identifier: MIT
#include "packetgrid/sim/engine.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <memory>

#include "packetgrid/control/dc_opf.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/sim_time.hpp"
#include "packetgrid/core/thread_pool.hpp"
#include "packetgrid/grid/matpower_reader.hpp"
#include "packetgrid/sim/csv_writer.hpp"
#include "packetgrid/sim/grid_metrics.hpp"
#include "packetgrid/sim/vpp_metrics.hpp"

namespace packetgrid::sim {

std::uint64_t vpp_seed(std::uint64_t seed, std::size_t index) {
    return seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull * (index + 1);
}

namespace {

struct VppSlot {
    std::unique_ptr<pem::Vpp> vpp;
    ReferenceSignal reference;
    VppMetrics metrics;
    std::int64_t period_ticks = 1;
    int injection = -1;
    double p_ref_mw = 0.0;
};

// An AGC participant resolved to a machine or a VPP.
struct Participant {
    int machine = -1;
    int vpp = -1;
    double own_ramp_mw_per_s = 0.0;
    double share_mw = 0.0;
};

struct AreaControl {
    int area = 0;
    std::unique_ptr<control::AreaAgc> agc;
    std::vector<Participant> participants;
};

// The MPC of one area and what it applies between solves (DESIGN.md section 6).
struct MpcControl {
    std::unique_ptr<control::MpcController> mpc;
    int area = 0;
    int area_number = 0;
    bool active = true;  // an operator may hand the area back to its AGC and take it again
    bool solve_now = false;
    // The area's AGC as the scenario gives it (all its units), for AGC mode; and as it runs
    // between MPC solves (machines only).
    std::vector<Participant> agc_participants, residual_participants;
    control::AreaAgcOptions agc_options, residual_options;
    std::vector<int> machines;        // dispatched machines, in the controller's order
    std::vector<int> vpps;            // dispatched VPPs
    std::vector<double> schedule_mw;  // P_G^r per dispatched machine
    std::string schedule_source;      // "dc_opf", or "initial_dispatch" for a case without costs
    double schedule_objective = 0.0;  // $/h, the OPF's
    std::vector<double> target_mw;    // the plan's set-point for the current step
    control::MpcPlan plan;
    bool has_plan = false;
    int plan_age = 0;  // steps since the plan was made
    std::vector<double> solve_ms;
    int fallbacks = 0, retried = 0, max_rounds = 0, max_line_rows = 0;
    double max_balance_slack_mw = 0.0;
};

double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    const std::size_t h = v.size() / 2;
    return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

std::string area_name(const Scenario& sc, int number) {
    for (const auto& a : sc.grid.areas)
        if (a.number == number) return a.name;
    return "area" + std::to_string(number);
}

std::unique_ptr<grid::GridDynamics> make_grid(const Scenario& sc) {
    const auto dir = sc.source.parent_path();
    const auto file = std::filesystem::path(sc.grid.case_file).is_absolute()
                          ? std::filesystem::path(sc.grid.case_file)
                          : dir / sc.grid.case_file;
    grid::Case c = grid::read_matpower(file);
    std::vector<grid::MachineSpec> machines;
    std::vector<bool> named(sc.grid.machines.size(), false);
    for (std::size_t g = 0; g < c.generators.size(); ++g) {
        const auto& gen = c.generators[g];
        if (!gen.in_service || gen.is_renewable()) continue;
        grid::MachineSpec m;
        m.generator = static_cast<int>(g);
        for (std::size_t k = 0; k < sc.grid.machines.size(); ++k)
            if (sc.grid.machines[k].name == gen.name) {
                m.params = sc.grid.machines[k].params;
                named[k] = true;
            }
        machines.push_back(m);
    }
    for (std::size_t k = 0; k < named.size(); ++k)
        if (!named[k])
            throw core::ConfigError(
                fmt::format("{}: grid.machine[{}].name = '{}' violates a machine "
                            "of the case (in service, not renewable)",
                            sc.source.string(), k, sc.grid.machines[k].name));
    return std::make_unique<grid::GridDynamics>(std::move(c), std::move(machines), sc.grid.options);
}

std::vector<CsvColumn> columns_for(const Scenario& sc, const grid::GridDynamics* g) {
    std::vector<CsvColumn> c{{"t_s", 3}};
    if (g) {
        c.push_back({"f_coi_hz", 7});
        for (int number : g->area_numbers()) {
            const std::string a = area_name(sc, number);
            c.push_back({"f_" + a + "_hz", 7});
            c.push_back({"ace_" + a + "_mw", 5});
            c.push_back({"p_tie_" + a + "_mw", 5});
        }
        for (int i = 0; i < g->machines(); ++i) {
            const std::string p = "gen_" + g->machine_name(i) + "_";
            c.push_back({p + "p_mw", 5});
            c.push_back({p + "p_ref_mw", 5});
            c.push_back({p + "p_m_mw", 5});
        }
        c.push_back({"load_mw", 5});
        c.push_back({"renewables_mw", 5});
    }
    for (const auto& v : sc.vpps) {
        const std::string p = "vpp_" + v.name + "_";
        for (const char* name : {"p_mw", "p_ref_mw", "p_base_mw", "p_total_mw"})
            c.push_back({p + name, 6});
        c.push_back({p + "soc", 6});
        c.push_back({p + "e_mwh", 6});
        c.push_back({p + "p_ch_max_mw", 6});
        c.push_back({p + "p_dis_max_mw", 6});
        c.push_back({p + "ramp_ch_mw_per_s", 6});
        c.push_back({p + "ramp_dis_mw_per_s", 6});
        for (const char* name :
             {"requests", "grants", "devices_on", "opted_out", "optout_events", "qos_violations"})
            c.push_back({p + name, -1});
    }
    return c;
}

void append_row(std::vector<double>& row, const pem::VirtualBatteryReport& r) {
    row.insert(row.end(), {r.p_mw, r.p_ref_mw, r.p_base_mw, r.p_total_mw, r.soc, r.e_mwh,
                           r.p_ch_max_mw, r.p_dis_max_mw, r.ramp_ch_mw_per_s, r.ramp_dis_mw_per_s,
                           double(r.requests), double(r.grants), double(r.devices_on),
                           double(r.opted_out), double(r.optout_events), double(r.qos_violations)});
}

double ace_mw(const grid::GridDynamics& g, int area, double bias_mw_per_hz) {
    return g.p_tie_mw(area) - g.p_tie_scheduled_mw(area) +
           bias_mw_per_hz * (g.area_f_hz(area) - g.options().frequency_hz);
}

}  // namespace

RunResult run_scenario(const Scenario& sc, OutputDir& out, const RunOptions& options) {
    using clock = std::chrono::steady_clock;
    const auto wall_start = clock::now();
    auto wall_s = [&] { return std::chrono::duration<double>(clock::now() - wall_start).count(); };
    core::ThreadPool pool(options.threads);

    // Build everything (and refuse bad names) before the first step.
    std::unique_ptr<grid::GridDynamics> grid = sc.grid.enabled ? make_grid(sc) : nullptr;
    const core::SimTime tick =
        core::SimTime::from_seconds(grid ? sc.grid.options.step_s : sc.device_step_s);
    std::vector<VppSlot> vpps;
    for (std::size_t i = 0; i < sc.vpps.size(); ++i) {
        const auto& spec = sc.vpps[i];
        const std::uint64_t seed = vpp_seed(sc.seed, i);
        VppSlot slot{nullptr, ReferenceSignal(spec.reference, seed), VppMetrics(1, 1.0)};
        if (spec.kind == "battery")
            slot.vpp = std::make_unique<pem::GridBatteryVpp>(spec.battery);
        else
            slot.vpp = options.make_fleet_vpp
                           ? options.make_fleet_vpp(i, spec)
                           : std::make_unique<pem::FleetVpp>(spec.vpp, seed, &pool);
        const double period_s = slot.vpp->period_s();
        slot.period_ticks = core::steps_per(core::SimTime::from_seconds(period_s), tick);
        if (slot.period_ticks <= 0)
            throw core::ConfigError(
                fmt::format("vpp '{}': its period {} s is not a whole number of "
                            "steps of {} s",
                            spec.name, period_s, tick.seconds()));
        slot.metrics = VppMetrics(slot.vpp->devices(), period_s);
        if (grid) slot.injection = grid->add_injection(spec.buses);
        vpps.push_back(std::move(slot));
    }
    std::vector<AreaControl> areas;
    if (grid && (sc.controller == "agc" || sc.controller == "mpc")) {
        for (const auto& o : sc.agc.areas) {
            AreaControl a;
            a.area = -1;
            for (int number : grid->area_numbers())
                if (area_name(sc, number) == o.area) a.area = grid->area_index(number);
            if (a.area < 0)
                throw core::ConfigError(fmt::format("{}: agc area '{}' is not an area of the grid",
                                                    sc.source.string(), o.area));
            for (const auto& p : o.participants) {
                Participant q;
                for (int m = 0; m < grid->machines(); ++m)
                    if (grid->machine_name(m) == p.unit) q.machine = m;
                for (std::size_t v = 0; v < sc.vpps.size(); ++v)
                    if (sc.vpps[v].name == p.unit) q.vpp = static_cast<int>(v);
                if (q.machine < 0 && q.vpp < 0)
                    throw core::ConfigError(
                        fmt::format("{}: agc participant '{}' is neither a machine nor a VPP",
                                    sc.source.string(), p.unit));
                a.participants.push_back(q);
            }
            a.agc = std::make_unique<control::AreaAgc>(o, sc.agc.period_s);
            areas.push_back(std::move(a));
        }
    }

    std::unique_ptr<MpcControl> mpc;
    if (grid && sc.controller == "mpc") {
        mpc = std::make_unique<MpcControl>();
        int number = -1;
        for (int n : grid->area_numbers())
            if (area_name(sc, n) == sc.mpc.area) number = n;
        if (number < 0)
            throw core::ConfigError(fmt::format("{}: mpc.area = '{}' is not an area of the grid",
                                                sc.source.string(), sc.mpc.area));
        mpc->area = grid->area_index(number);
        mpc->area_number = number;
        const auto& gc = grid->grid_case();
        std::vector<control::MpcGenerator> gens;
        std::vector<std::size_t> opf_generator;  // case generator row of each dispatched machine
        for (int m = 0; m < grid->machines(); ++m) {
            if (grid->machine_area(m) != mpc->area) continue;
            const auto& gen = grid->machine_generator(m);
            const auto gi = static_cast<std::size_t>(&gen - gc.generators.data());
            double cost = 0.0;
            for (const auto& [name, c] : sc.mpc.deviation_cost)
                if (name == grid->machine_name(m)) cost = c;
            if (cost == 0.0 && gi < gc.gencost.size() && gc.gencost[gi].model == 2 &&
                gc.gencost[gi].coefficients.size() >= 3)
                cost = gc.gencost[gi].coefficients[gc.gencost[gi].coefficients.size() - 3];
            if (!(cost > 0.0))
                throw core::ConfigError(
                    fmt::format("{}: machine '{}' has no quadratic cost in the case; give it "
                                "mpc.deviation_cost.{} = c ($/h per MW^2)",
                                sc.source.string(), grid->machine_name(m), grid->machine_name(m)));
            gens.push_back({grid->machine_name(m), gc.bus_index(gen.bus), gen.pmin_mw, gen.pmax_mw,
                            gen.ramp_agc_mw_per_min, cost});
            mpc->machines.push_back(m);
            opf_generator.push_back(gi);
        }
        // The schedule P_G^r (DESIGN.md section 6): the case's DC OPF with its own costs. A case
        // without costs (deviation costs from the scenario) keeps its initial dispatch.
        if (gc.gencost.empty()) {
            mpc->schedule_source = "initial_dispatch";
        } else {
            const control::DcOpfResult opf = control::solve_dc_opf(gc);
            if (opf.status != control::QpStatus::kSolved)
                throw core::ConfigError(fmt::format(
                    "{}: the DC OPF of case '{}' that gives the MPC's schedule failed ({})",
                    sc.source.string(), gc.name, control::to_string(opf.status)));
            mpc->schedule_source = "dc_opf";
            mpc->schedule_objective = opf.objective;
            for (std::size_t gi : opf_generator) mpc->schedule_mw.push_back(opf.pg_mw[gi]);
        }
        std::vector<control::MpcVpp> mv;
        for (std::size_t v = 0; v < sc.vpps.size(); ++v) {
            const auto& spec = sc.vpps[v];
            control::MpcVpp d;
            d.name = spec.name;
            bool in_area = true;
            for (int bus : spec.buses) {
                const int row = gc.bus_index(bus);
                d.buses.push_back(row);
                in_area &= row >= 0 && gc.buses[static_cast<std::size_t>(row)].area == number;
            }
            if (!in_area) continue;
            // A PEM fleet maps onto Eq. (1) with efficiency 1 (DESIGN.md section 4).
            if (spec.kind == "battery") {
                d.eta_ch = spec.battery.eta_ch;
                d.eta_dis = spec.battery.eta_dis;
                d.rating_mw = spec.battery.power_mw;
            } else {
                d.rating_mw = spec.vpp.offer_mw;
            }
            mv.push_back(d);
            mpc->vpps.push_back(static_cast<int>(v));
        }
        mpc->mpc = std::make_unique<control::MpcController>(
            control::make_mpc_network(gc, number), std::move(gens), std::move(mv), sc.mpc.options);
        // Between solves the area's AGC acts on its machines only (its VPPs follow the plan).
        for (auto& a : areas) {
            if (a.area != mpc->area) continue;
            std::vector<Participant> kept;
            control::AreaAgcOptions o = a.agc->options();
            mpc->agc_participants = a.participants;
            mpc->agc_options = o;
            o.participants.clear();
            for (std::size_t j = 0; j < a.participants.size(); ++j)
                if (a.participants[j].machine >= 0) {
                    kept.push_back(a.participants[j]);
                    o.participants.push_back(a.agc->options().participants[j]);
                }
            a.participants = kept;
            mpc->residual_participants = kept;
            mpc->residual_options = o;
            a.agc = std::make_unique<control::AreaAgc>(o, sc.agc.period_s);
        }
    }

    for (std::size_t i = 0; i < vpps.size(); ++i) {
        if (options.progress && vpps[i].vpp->devices() > 1)
            fmt::print(stderr, "[{}] burn-in of vpp '{}': {} devices, {:.1f} h\n", sc.name,
                       sc.vpps[i].name, vpps[i].vpp->devices(), sc.vpps[i].vpp.fleet.burn_in_h);
        vpps[i].vpp->burn_in();
        if (grid) grid->set_injection_mw(vpps[i].injection, -vpps[i].vpp->report().p_total_mw);
    }
    GridMetrics grid_metrics;
    // Each area's frequency bias, fixed for the run: the AGC's own, or the natural beta.
    std::vector<double> area_bias;
    if (grid) {
        grid->initialize();
        for (int a = 0; a < static_cast<int>(grid->area_numbers().size()); ++a)
            area_bias.push_back(grid->natural_bias_mw_per_hz(a));
        for (auto& a : areas)
            if (a.agc->options().bias_mw_per_hz > 0.0)
                area_bias[static_cast<std::size_t>(a.area)] = a.agc->options().bias_mw_per_hz;
        grid_metrics = GridMetrics(*grid);
    }
    // Machines the MPC dispatches: their set-point follows the plan plus the residual AGC's
    // share at the machine's ramp rate.
    std::vector<int> mpc_slot(grid ? static_cast<std::size_t>(grid->machines()) : 0, -1);
    std::vector<double> agc_share_mw(mpc_slot.size(), 0.0);
    if (mpc) {
        for (std::size_t g = 0; g < mpc->machines.size(); ++g) {
            const int m = mpc->machines[g];
            mpc_slot[static_cast<std::size_t>(m)] = static_cast<int>(g);
            if (mpc->schedule_source == "initial_dispatch")
                mpc->schedule_mw.push_back(grid->machine_p_initial_mw(m));
        }
        mpc->target_mw = mpc->schedule_mw;
    }
    auto machine_base_mw = [&](int m) {
        const int g = mpc_slot.empty() ? -1 : mpc_slot[static_cast<std::size_t>(m)];
        return g >= 0 ? mpc->target_mw[static_cast<std::size_t>(g)] : grid->machine_p_initial_mw(m);
    };
    const std::int64_t mpc_every =
        mpc ? core::steps_per(core::SimTime::from_seconds(sc.mpc.options.sample_s), tick) : 0;
    if (mpc && mpc_every <= 0)
        throw core::ConfigError(
            fmt::format("{}: mpc.sample_s = {} is not a whole number of grid steps",
                        sc.source.string(), sc.mpc.options.sample_s));
    auto area_ace_mw = [&](int area) {
        return ace_mw(*grid, area, area_bias[static_cast<std::size_t>(area)]);
    };

    RunResult result;
    result.timeseries = out.stage("timeseries.csv");
    CsvWriter csv(result.timeseries, columns_for(sc, grid.get()));
    const std::int64_t steps = core::steps_per(core::SimTime::from_seconds(sc.duration_s), tick);
    const std::int64_t record_every = std::max<std::int64_t>(
        1, core::steps_per(core::SimTime::from_seconds(sc.record_period_s), tick));
    const std::int64_t agc_every =
        grid ? core::steps_per(core::SimTime::from_seconds(sc.agc.period_s), tick) : 0;
    const auto burn_wall_s = wall_s();
    nlohmann::ordered_json event_log = nlohmann::ordered_json::array();
    std::int64_t next_progress = 1;
    std::vector<double> row;
    std::vector<control::ParticipantState> states;
    std::vector<double> shares;
    std::vector<control::AgcLimitEvent> limit_events;
    std::future<control::MpcPlan> mpc_solve;  // the solve in flight (mpc_off_thread)
    std::int64_t mpc_samples_skipped = 0;
    auto load_rows = [&](const std::string& area, const std::vector<int>& buses) {
        std::vector<int> rows;
        const auto& gc = grid->grid_case();
        for (std::size_t b = 0; b < gc.buses.size(); ++b) {
            const bool in_area = !area.empty() && area_name(sc, gc.buses[b].area) == area;
            bool listed = false;
            for (int n : buses) listed |= n == gc.buses[b].number;
            if (in_area || listed) rows.push_back(static_cast<int>(b));
        }
        return rows;
    };
    std::int64_t operator_commands = 0;
    // An operator's command (HIL, docs/protocol.md), applied at this instant before the
    // controllers; returns why it was refused, or "" when applied.
    auto apply_command = [&](const OperatorCommand& c) -> std::string {
        using Kind = OperatorCommand::Kind;
        if (!grid) return "the scenario has no grid";
        if (c.kind == Kind::kLoadStep) {
            const std::vector<int> rows = load_rows(c.area, {});
            if (rows.empty()) return fmt::format("no area '{}'", c.area);
            grid->step_load(rows, c.delta_mw);
            return "";
        }
        if (c.kind == Kind::kAgcGain) {
            for (auto& a : areas) {
                if (area_name(sc, grid->area_numbers()[static_cast<std::size_t>(a.area)]) != c.area)
                    continue;
                control::AreaAgcOptions o = a.agc->options();
                o.ki_per_s = c.ki_per_s;
                const double z_mw = a.agc->integrator_mw();
                a.agc = std::make_unique<control::AreaAgc>(o, sc.agc.period_s);
                a.agc->reset_integrator(z_mw);
                if (mpc && a.area == mpc->area) {
                    mpc->agc_options.ki_per_s = c.ki_per_s;
                    mpc->residual_options.ki_per_s = c.ki_per_s;
                }
                return "";
            }
            return fmt::format("no AGC area '{}'", c.area);
        }
        if (!mpc) return "the scenario has no MPC ([mpc] with controller = \"mpc\")";
        if (c.kind == Kind::kMpcTuning) {
            if (mpc_solve.valid()) mpc_solve.wait();  // the worker's controller is replaced
            control::MpcOptions o = mpc->mpc->options();
            if (c.horizon_steps) o.horizon_steps = *c.horizon_steps;
            if (c.throughput_cost_per_mw) o.throughput_cost_per_mw = *c.throughput_cost_per_mw;
            if (c.vpp_regularization) o.vpp_regularization = *c.vpp_regularization;
            if (c.balance_penalty_per_mw) o.balance_penalty_per_mw = *c.balance_penalty_per_mw;
            if (c.soc_penalty_per_mwh) o.soc_penalty_per_mwh = *c.soc_penalty_per_mwh;
            std::string why;
            if (!o.is_valid(&why)) return why;
            mpc->mpc = std::make_unique<control::MpcController>(
                control::make_mpc_network(grid->grid_case(), mpc->area_number),
                mpc->mpc->generators(), mpc->mpc->vpps(), o);
            mpc->solve_now = mpc->active;
            return "";
        }
        const bool want_mpc = c.controller == "mpc";
        if (want_mpc == mpc->active) return "";
        mpc->active = want_mpc;
        for (auto& a : areas) {
            if (a.area != mpc->area) continue;
            a.participants = want_mpc ? mpc->residual_participants : mpc->agc_participants;
            for (auto& p : a.participants) p.share_mw = 0.0;
            a.agc = std::make_unique<control::AreaAgc>(
                want_mpc ? mpc->residual_options : mpc->agc_options, sc.agc.period_s);
        }
        // Under AGC the dispatched machines return to the schedule plus their AGC share and
        // the VPPs follow the AGC (or nothing); under MPC a plan is made at once.
        std::fill(agc_share_mw.begin(), agc_share_mw.end(), 0.0);
        if (!want_mpc) {
            mpc->target_mw = mpc->schedule_mw;
            for (int v : mpc->vpps) vpps[static_cast<std::size_t>(v)].p_ref_mw = 0.0;
        }
        mpc->solve_now = want_mpc;
        return "";
    };
    // A new plan from the MPC: its first step becomes the machines' targets and the VPPs'
    // references; the residual AGC restarts under it.
    auto apply_plan = [&](control::MpcPlan plan, double t_s) {
        mpc->solve_ms.push_back(plan.solve_ms);
        if (!mpc->active) return;  // the operator handed the area to AGC meanwhile
        mpc->retried += plan.retried;
        mpc->max_rounds = std::max(mpc->max_rounds, plan.lazy_rounds);
        mpc->max_line_rows = std::max(mpc->max_line_rows, plan.line_rows);
        for (const auto& why : plan.dropped) {
            event_log.push_back({{"t_s", t_s}, {"kind", "mpc_vpp_dropped"}, {"why", why}});
            if (options.progress)
                fmt::print(stderr, "[{}] t = {:.0f} s: MPC dropped VPP {}\n", sc.name, t_s, why);
        }
        if (plan.ok()) {
            mpc->plan = std::move(plan);
            mpc->has_plan = true;
            mpc->plan_age = 0;
            mpc->max_balance_slack_mw =
                std::max(mpc->max_balance_slack_mw, mpc->plan.balance_slack_mw);
        } else {
            // The previous plan, shifted one step (held at its last step when used up).
            ++mpc->fallbacks;
            ++mpc->plan_age;
            event_log.push_back({{"t_s", t_s},
                                 {"kind", "mpc_fallback"},
                                 {"status", control::to_string(plan.status)}});
        }
        if (mpc->has_plan) {
            const auto step = static_cast<std::size_t>(
                std::min<int>(mpc->plan_age, static_cast<int>(mpc->plan.gen_p_mw.size()) - 1));
            mpc->target_mw = mpc->plan.gen_p_mw[step];
            for (std::size_t j = 0; j < mpc->vpps.size(); ++j)
                vpps[static_cast<std::size_t>(mpc->vpps[j])].p_ref_mw =
                    mpc->plan.vpp_active[j] ? mpc->plan.vpp_p_mw[step][j] : 0.0;
        }
        // The residual AGC starts from zero under each new plan.
        for (auto& a : areas)
            if (a.area == mpc->area) {
                a.agc->reset_integrator(0.0);
                for (auto& p : a.participants) p.share_mw = 0.0;
            }
        std::fill(agc_share_mw.begin(), agc_share_mw.end(), 0.0);
    };
    for (std::int64_t k = 0; k < steps; ++k) {
        const core::SimTime t = k * tick;
        const double t_s = t.seconds();
        if (options.before_grid_step) options.before_grid_step(k, t_s);
        if (options.poll_commands)
            for (const auto& c : options.poll_commands()) {
                const std::string why = apply_command(c.command);
                ++operator_commands;
                auto entry = nlohmann::ordered_json{{"t_s", t_s}, {"kind", "operator"}};
                entry["command"] = nlohmann::ordered_json::parse(c.text, nullptr, false);
                entry["applied"] = why.empty();
                if (!why.empty()) entry["why"] = why;
                event_log.push_back(entry);
                if (options.progress)
                    fmt::print(stderr, "[{}] t = {:.2f} s: operator {} {}{}\n", sc.name, t_s,
                               c.text, why.empty() ? "applied" : "refused: ", why);
            }
        // 0. The MPC, on what is measured at this instant (before its events): it learns of
        // a disturbance from the meters, never from the event list.
        if (mpc && mpc->active && (k % mpc_every == 0 || mpc->solve_now)) {
            mpc->solve_now = false;
            control::MpcInput in;
            for (std::size_t g = 0; g < mpc->machines.size(); ++g)
                in.gen_p_mw.push_back(grid->machine_p_ref_mw(mpc->machines[g]));
            in.gen_schedule_mw = mpc->schedule_mw;
            Eigen::VectorXd inj = grid->metered_injection_mw();
            const auto& gc = grid->grid_case();
            for (int v : mpc->vpps) {
                const auto& r = vpps[static_cast<std::size_t>(v)].vpp->report();
                const auto& spec = sc.vpps[static_cast<std::size_t>(v)];
                control::MpcVppState st;
                st.e_mwh = r.e_mwh;
                st.e_min_mwh =
                    spec.kind == "battery" ? spec.battery.soc_min * r.e_capacity_mwh : 0.0;
                st.e_max_mwh = spec.kind == "battery" ? spec.battery.soc_max * r.e_capacity_mwh
                                                      : r.e_capacity_mwh;
                st.p_mw = r.p_mw;
                const double margin = spec.kind == "fleet" ? sc.mpc.fleet_limit_fraction : 1.0;
                st.p_ch_max_mw = margin * r.p_ch_max_mw;
                st.p_dis_max_mw = margin * r.p_dis_max_mw;
                st.ramp_ch_mw_per_s = r.ramp_ch_mw_per_s;
                st.ramp_dis_mw_per_s = r.ramp_dis_mw_per_s;
                in.vpps.push_back(st);
                // Its baseline belongs with the load forecast (DESIGN.md section 4).
                for (int bus : spec.buses)
                    inj[gc.bus_index(bus)] -= r.p_base_mw / static_cast<double>(spec.buses.size());
            }
            // Persistence: the forecast is flat at what is metered now.
            in.bus_injection_mw.push_back(std::move(inj));
            in.area_export_mw = grid->p_tie_scheduled_mw(mpc->area);
            if (options.mpc_off_thread) {
                // Real time: the solve runs on a worker; its plan applies at the first grid
                // step after it is done. A sample that finds the last solve still running
                // is skipped (counted).
                if (mpc_solve.valid()) {
                    ++mpc_samples_skipped;
                } else {
                    mpc_solve = std::async(
                        std::launch::async,
                        [ctl = mpc->mpc.get(), in = std::move(in)] { return ctl->solve(in); });
                }
            } else {
                apply_plan(mpc->mpc->solve(in), t_s);
            }
        }
        if (mpc_solve.valid() &&
            mpc_solve.wait_for(std::chrono::seconds(0)) == std::future_status::ready)
            apply_plan(mpc_solve.get(), t_s);
        // 1. Events at exactly this instant.
        for (const auto& e : sc.events) {
            if (core::SimTime::from_seconds(e.t_s).us != t.us) continue;
            if (e.kind == "load_step") {
                const std::vector<int> rows = load_rows(e.area, e.buses);
                if (rows.empty())
                    throw core::ConfigError(fmt::format("{}: load_step at t = {} s has no buses",
                                                        sc.source.string(), e.t_s));
                grid->step_load(rows, e.delta_mw);
            } else if (e.kind == "machine_trip") {
                int m = -1;
                for (int i = 0; i < grid->machines(); ++i)
                    if (grid->machine_name(i) == e.unit) m = i;
                if (m < 0)
                    throw core::ConfigError(fmt::format(
                        "{}: machine_trip unit '{}' is not a machine", sc.source.string(), e.unit));
                grid->trip_machine(m);
            } else {
                if (e.branch > static_cast<std::int64_t>(grid->grid_case().branches.size()))
                    throw core::ConfigError(fmt::format("{}: branch_trip row {} is not a branch",
                                                        sc.source.string(), e.branch));
                grid->trip_branch(static_cast<int>(e.branch - 1));
            }
            event_log.push_back({{"t_s", t_s}, {"kind", e.kind}, {"delta_mw", e.delta_mw}});
            if (options.progress)
                fmt::print(stderr, "[{}] t = {:.2f} s: {}\n", sc.name, t_s, e.kind);
        }
        // 2-3. Measurements and controllers, slowest first: AGC, then the coordinators.
        if (!areas.empty() && k % agc_every == 0) {
            for (auto& a : areas) {
                states.clear();
                for (const auto& p : a.participants) {
                    control::ParticipantState s;
                    s.previous_mw = p.share_mw;
                    if (p.machine >= 0) {
                        // Range from the case's limits, ramp from its RAMP_AGC (MW/min;
                        // unlimited when absent).
                        const auto& gen = grid->machine_generator(p.machine);
                        const double p0 = machine_base_mw(p.machine);
                        s.lower_mw = gen.pmin_mw - p0;
                        s.upper_mw = gen.pmax_mw - p0;
                        s.ramp_mw_per_s =
                            gen.ramp_agc_mw_per_min > 0.0 ? gen.ramp_agc_mw_per_min / 60.0 : 1e9;
                        if (!grid->machine_in_service(p.machine)) s.lower_mw = s.upper_mw = 0.0;
                    } else {
                        const auto& r = vpps[static_cast<std::size_t>(p.vpp)].vpp->report();
                        // Ramp from what it delivers: a saturated VPP's power has already
                        // dropped, whatever it was asked for.
                        s.previous_mw = -r.p_mw;
                        s.lower_mw = -r.p_ch_max_mw;
                        s.upper_mw = r.p_dis_max_mw;
                        s.ramp_mw_per_s = std::max(r.ramp_ch_mw_per_s, r.ramp_dis_mw_per_s);
                    }
                    states.push_back(s);
                }
                for (std::size_t j = 0; j < a.participants.size(); ++j) {
                    const auto& po = a.agc->options().participants[j];
                    if (po.ramp_mw_per_s > 0.0) states[j].ramp_mw_per_s = po.ramp_mw_per_s;
                }
                limit_events.clear();
                a.agc->update(area_ace_mw(a.area), states, shares, &limit_events);
                for (std::size_t j = 0; j < a.participants.size(); ++j) {
                    auto& p = a.participants[j];
                    p.share_mw = shares[j];
                    if (p.machine >= 0 && mpc && mpc_slot[static_cast<std::size_t>(p.machine)] >= 0)
                        agc_share_mw[static_cast<std::size_t>(p.machine)] = p.share_mw;
                    else if (p.machine >= 0)
                        grid->set_p_ref_mw(p.machine,
                                           grid->machine_p_initial_mw(p.machine) + p.share_mw);
                    else
                        vpps[static_cast<std::size_t>(p.vpp)].p_ref_mw =
                            -p.share_mw;  // DESIGN.md 3
                }
                for (const auto& le : limit_events) {
                    const auto& unit = a.agc->options()
                                           .participants[static_cast<std::size_t>(le.participant)]
                                           .unit;
                    event_log.push_back({{"t_s", t_s},
                                         {"kind", le.saturated ? "agc_limit" : "agc_available"},
                                         {"unit", unit},
                                         {"share_mw", le.share_mw}});
                    if (options.progress)
                        fmt::print(
                            stderr,
                            "[{}] t = {:.0f} s: AGC {} '{}' (share {:.1f} MW); renormalized\n",
                            sc.name, t_s,
                            le.saturated ? "limit reached by" : "available again:", unit,
                            le.share_mw);
                }
            }
        }
        for (std::size_t i = 0; i < vpps.size(); ++i) {
            auto& v = vpps[i];
            if (k % v.period_ticks != 0) continue;
            const double ref = grid ? v.p_ref_mw : v.reference.at(t_s);
            const auto& r = v.vpp->step(ref);
            v.metrics.add(r, t_s + v.vpp->period_s());
            if (grid) grid->set_injection_mw(v.injection, -r.p_total_mw);
        }
        // The MPC's machines move toward plan + residual AGC at their ramp rate.
        if (mpc)
            for (std::size_t g = 0; g < mpc->machines.size(); ++g) {
                const int m = mpc->machines[g];
                const double ramp = grid->machine_generator(m).ramp_agc_mw_per_min / 60.0;
                const double want = mpc->target_mw[g] + agc_share_mw[static_cast<std::size_t>(m)];
                const double now = grid->machine_p_ref_mw(m);
                const double step = ramp > 0.0 ? ramp * tick.seconds() : 1e9;
                grid->set_p_ref_mw(m, now + std::clamp(want - now, -step, step));
            }
        // 4. The plant.
        const double t_end_s = ((k + 1) * tick).seconds();
        if (grid) {
            grid->step();
            grid_metrics.add(*grid, tick.seconds(), area_ace_mw);
        }
        if ((k + 1) % record_every == 0) {
            row.assign(1, t_end_s);
            if (grid) {
                row.push_back(grid->f_coi_hz());
                for (int a = 0; a < static_cast<int>(grid->area_numbers().size()); ++a) {
                    row.push_back(grid->area_f_hz(a));
                    row.push_back(grid_metrics.last_ace_mw(a));
                    row.push_back(grid->p_tie_mw(a));
                }
                for (int m = 0; m < grid->machines(); ++m) {
                    row.push_back(grid->machine_pe_mw(m));
                    row.push_back(grid->machine_p_ref_mw(m));
                    row.push_back(grid->machine_pm_mw(m));
                }
                row.push_back(grid->load_mw());
                row.push_back(grid->renewables_mw());
            }
            for (auto& v : vpps) append_row(row, v.vpp->report());
            csv.write_row(row);
        }
        if (options.progress && (k + 1) * 10 >= next_progress * steps) {
            fmt::print(stderr, "[{}] t = {:.0f} / {:.0f} s ({}%), wall {:.1f} s\n", sc.name,
                       t_end_s, sc.duration_s, next_progress * 10, wall_s());
            ++next_progress;
        }
    }
    csv.close();

    nlohmann::ordered_json& s = result.summary;
    s["scenario"] = sc.name;
    s["controller"] = sc.controller;
    s["seed"] = sc.seed;
    s["duration_s"] = sc.duration_s;
    s["device_step_s"] = sc.device_step_s;
    if (grid) {
        s["grid_step_s"] = sc.grid.options.step_s;
        grid_metrics.to_json(
            *grid, [&](int number) { return area_name(sc, number); }, s);
        s["events"] = event_log;
        if (options.poll_commands) s["operator_commands"] = operator_commands;
    }
    if (mpc) {
        auto& m = s["mpc"];
        m["area"] = sc.mpc.area;
        m["backend"] = sc.mpc.backend;
        m["sample_s"] = sc.mpc.options.sample_s;
        m["horizon_steps"] = sc.mpc.options.horizon_steps;
        m["schedule"] = mpc->schedule_source;
        if (mpc->schedule_source == "dc_opf") m["schedule_objective"] = mpc->schedule_objective;
        for (std::size_t g = 0; g < mpc->machines.size(); ++g)
            m["schedule_mw"][grid->machine_name(mpc->machines[g])] = mpc->schedule_mw[g];
        m["solves"] = mpc->solve_ms.size();
        if (options.mpc_off_thread) m["samples_skipped"] = mpc_samples_skipped;
        m["fallbacks"] = mpc->fallbacks;
        m["ipopt_retries"] = mpc->retried;
        m["lazy_rounds_max"] = mpc->max_rounds;
        m["line_rows_max"] = mpc->max_line_rows;
        m["balance_slack_max_mw"] = mpc->max_balance_slack_mw;
    }
    for (std::size_t i = 0; i < vpps.size(); ++i) {
        auto j = vpps[i].metrics.to_json();
        j["kind"] = sc.vpps[i].kind;
        j["devices"] = vpps[i].vpp->devices();
        if (sc.vpps[i].kind == "fleet") {
            j["coordinator"] = pem::to_string(sc.vpps[i].vpp.coordinator.rule);
            j["offer_mw"] = sc.vpps[i].vpp.offer_mw;
        }
        s["vpp"][sc.vpps[i].name] = j;
    }
    // Wall-clock values: the only keys that may differ between two runs of one scenario.
    s["wall_s"] = wall_s();
    s["burn_in_wall_s"] = burn_wall_s;
    if (mpc) {
        s["mpc"]["solve_ms_median"] = median(mpc->solve_ms);
        s["mpc"]["solve_ms_max"] =
            mpc->solve_ms.empty() ? 0.0
                                  : *std::max_element(mpc->solve_ms.begin(), mpc->solve_ms.end());
    }
    if (options.finish_summary) options.finish_summary(s);
    out.write_text("summary.json", s.dump(2) + "\n");
    out.write_text("scenario.resolved.toml", resolved_toml(sc));
    return result;
}

}  // namespace packetgrid::sim
