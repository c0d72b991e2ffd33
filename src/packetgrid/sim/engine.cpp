// SPDX-License-Identifier: MIT
#include "packetgrid/sim/engine.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <optional>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/sim_time.hpp"
#include "packetgrid/core/thread_pool.hpp"
#include "packetgrid/grid/matpower_reader.hpp"
#include "packetgrid/pem/fleet_vpp.hpp"
#include "packetgrid/pem/grid_battery.hpp"
#include "packetgrid/phasor/ac_grid_dynamics.hpp"
#include "packetgrid/phasor/transient_simulation.hpp"
#include "packetgrid/sim/detail/agc_loop.hpp"
#include "packetgrid/sim/detail/event_log.hpp"
#include "packetgrid/sim/detail/events.hpp"
#include "packetgrid/sim/detail/machine_setpoints.hpp"
#include "packetgrid/sim/detail/mpc_loop.hpp"
#include "packetgrid/sim/detail/timeseries.hpp"
#include "packetgrid/sim/detail/vpp_port.hpp"
#include "packetgrid/sim/grid_metrics.hpp"

namespace packetgrid::sim {

using detail::VppPort;

std::uint64_t vpp_seed(std::uint64_t seed, std::size_t index) {
    return seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull * (index + 1);
}

namespace {

using Clock = std::chrono::steady_clock;

// Who sets a VPP's reference, one writer at a time (docs/architecture.md, "Who drives a
// VPP"): with no grid its own signal; on a grid the MPC while it controls the VPP's area,
// else the AGC if the VPP takes part in it, else nothing (the reference stays 0).
enum class VppDriver { kSignal, kNone, kAgc, kMpc };

// The case's machines with the scenario's parameters; every [[grid.machine]] must name one.
std::unique_ptr<grid::GridModel> make_grid(const Scenario& sc) {
    const auto file = std::filesystem::path(sc.grid.case_file).is_absolute()
                          ? std::filesystem::path(sc.grid.case_file)
                          : sc.source.parent_path() / sc.grid.case_file;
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
            sc.refuse(fmt::format("grid.machine[{}]", k), "name",
                      core::value_text(sc.grid.machines[k].name),
                      "a machine of the case (in service, not renewable)");
    if (sc.grid.model == GridModelKind::kAc) {
        std::optional<phasor::DyrFile> dyr;
        if (!sc.grid.dyr.empty()) {
            const auto path = std::filesystem::path(sc.grid.dyr).is_absolute()
                                  ? std::filesystem::path(sc.grid.dyr)
                                  : sc.source.parent_path() / sc.grid.dyr;
            dyr = phasor::read_dyr(path);
        }
        return std::make_unique<phasor::AcGridDynamics>(
            std::move(c), std::move(machines), sc.grid.options, dyr,
            phasor::parse_load_model(sc.grid.loads, "grid.loads"));
    }
    return std::make_unique<grid::GridDynamics>(std::move(c), std::move(machines), sc.grid.options);
}

}  // namespace

struct Engine::Impl {
    const Scenario& sc;
    RunOptions options;
    Clock::time_point wall_start = Clock::now();
    core::ThreadPool pool;
    std::unique_ptr<grid::GridModel> grid;
    core::SimTime tick;
    std::vector<VppPort> vpps;
    std::vector<VppDriver> drivers;                    // per VPP
    std::vector<std::optional<double>> agc_shares_mw;  // per VPP, this AGC cycle's
    detail::MachineSetpoints setpoints;
    std::unique_ptr<detail::AgcLoop> agc;
    std::unique_ptr<detail::MpcLoop> mpc;
    std::vector<detail::ScheduledEvent> events;
    detail::EventLog log;
    GridMetrics grid_metrics;
    std::vector<double> area_bias_mw_per_hz;  // fixed for the run: the AGC's, or natural beta
    std::unique_ptr<detail::TimeseriesRecorder> timeseries;
    RunResult result;
    std::int64_t steps = 0, record_every = 1, agc_every = 0;
    std::int64_t k = 0;  // the step in progress
    std::int64_t next_progress = 1;
    std::int64_t operator_commands = 0;
    std::int64_t live_every = 0;  // base steps per live sample (0: none)
    std::size_t events_live = 0;  // event log entries already in a live sample
    double burn_in_wall_s = 0.0;

    Impl(const Scenario& scenario, const RunOptions& o)
        : sc(scenario), options(o), pool(o.threads), log(scenario.name, o.progress) {}

    double wall_s() const {
        return std::chrono::duration<double>(Clock::now() - wall_start).count();
    }
    double ace_mw(int area) const {
        return grid->p_tie_mw(area) - grid->p_tie_scheduled_mw(area) +
               area_bias_mw_per_hz[static_cast<std::size_t>(area)] *
                   (grid->area_f_hz(area) - grid->options().frequency_hz);
    }
    void build();
    void build_vpps();
    void build_controllers();
    void assign_drivers();
    // The phases of a step, in order.
    void apply_operator_commands(double t_s);
    void mpc_sample(double t_s);
    void apply_events(core::SimTime t);
    void agc_cycle(double t_s);
    void step_vpps(double t_s);
    void step_plant();
    void record(double t_end_s);
    nlohmann::ordered_json live_sample(double t_s);

    std::string apply_command(const OperatorCommand& c);
    void apply_plan(const detail::PlanStep& step);
    std::string switch_controller(Controller c);
    void write_summary(nlohmann::ordered_json& s) const;
};

void Engine::Impl::build_vpps() {
    for (std::size_t i = 0; i < sc.vpps.size(); ++i) {
        const auto& spec = sc.vpps[i];
        const std::uint64_t seed = vpp_seed(sc.seed, i);
        if (grid)
            for (int bus : spec.buses)
                if (grid->grid_case().bus_index(bus) < 0)
                    sc.refuse(fmt::format("vpp[{}]", i), "buses", std::to_string(bus),
                              "bus numbers of the case");
        std::unique_ptr<pem::Vpp> vpp;
        if (spec.kind == VppKind::kBattery)
            vpp = std::make_unique<pem::GridBatteryVpp>(spec.battery);
        else if (options.make_fleet_vpp)
            vpp = options.make_fleet_vpp(i, spec);
        else
            vpp = std::make_unique<pem::FleetVpp>(spec.vpp, seed, &pool);
        vpps.emplace_back(spec, std::move(vpp), seed, tick);
        if (grid) vpps.back().connect(*grid);
    }
}

void Engine::Impl::build() {
    if (sc.grid.enabled) grid = make_grid(sc);
    tick = core::SimTime::from_seconds(grid ? sc.grid.options.step_s : sc.device_step_s);
    build_vpps();
    if (grid) {
        setpoints = detail::MachineSetpoints(grid->machines());
        events = detail::schedule_events(sc, *grid);
        build_controllers();
    }
    assign_drivers();
}

void Engine::Impl::build_controllers() {
    if (sc.controller == Controller::kAgc || sc.controller == Controller::kMpc)
        agc = std::make_unique<detail::AgcLoop>(sc, *grid, vpps);
    if (sc.controller != Controller::kMpc) return;
    mpc = std::make_unique<detail::MpcLoop>(sc, *grid, vpps, tick, options.mpc_off_thread);
    const std::vector<int>& machines = mpc->machines();
    for (std::size_t slot = 0; slot < machines.size(); ++slot)
        setpoints.dispatch_by_mpc(machines[slot], static_cast<int>(slot));
    // Between solves the area's AGC acts on its machines only (its VPPs follow the plan).
    agc->set_residual(mpc->area(), true);
}

void Engine::Impl::assign_drivers() {
    drivers.assign(vpps.size(), grid ? VppDriver::kNone : VppDriver::kSignal);
    if (!grid) return;
    for (std::size_t v = 0; v < vpps.size(); ++v)
        if (agc && agc->has_vpp_participant(static_cast<int>(v))) drivers[v] = VppDriver::kAgc;
    if (mpc && mpc->active())
        for (const int v : mpc->vpps()) drivers[static_cast<std::size_t>(v)] = VppDriver::kMpc;
}

Engine::Engine(const Scenario& scenario, const RunOptions& options)
    : impl_(std::make_unique<Impl>(scenario, options)) {
    impl_->build();
}

Engine::~Engine() = default;

void Engine::start(OutputDir& out) {
    Impl& e = *impl_;
    for (auto& v : e.vpps) v.burn_in(e.grid.get(), e.options.progress, e.sc.name, e.options.stop);
    if (e.grid) {
        e.grid->initialize();
        for (int a = 0; a < static_cast<int>(e.grid->area_numbers().size()); ++a) {
            const double agc_bias = e.agc ? e.agc->bias_mw_per_hz(a) : 0.0;
            e.area_bias_mw_per_hz.push_back(agc_bias > 0.0 ? agc_bias
                                                           : e.grid->natural_bias_mw_per_hz(a));
        }
        e.grid_metrics = GridMetrics(*e.grid);
        if (e.mpc) e.setpoints.targets_mw() = e.mpc->start(*e.grid);
    }
    e.result.timeseries = out.stage("timeseries.csv");
    e.timeseries = std::make_unique<detail::TimeseriesRecorder>(e.result.timeseries, e.sc,
                                                                e.grid.get(), e.vpps);
    e.steps = core::steps_per(core::SimTime::from_seconds(e.sc.duration_s), e.tick);
    e.record_every = std::max<std::int64_t>(
        1, core::steps_per(core::SimTime::from_seconds(e.sc.record_period_s), e.tick));
    if (e.grid)
        e.agc_every = core::steps_per(core::SimTime::from_seconds(e.sc.agc.period_s), e.tick);
    if (e.options.on_live_sample)
        e.live_every = std::max<std::int64_t>(
            1, core::steps_per(core::SimTime::from_seconds(e.options.live_period_s), e.tick));
    e.burn_in_wall_s = e.wall_s();
}

bool Engine::done() const {
    return impl_->k >= impl_->steps;
}

void Engine::step() {
    Impl& e = *impl_;
    const core::SimTime t = e.k * e.tick;
    const double t_s = t.seconds();
    if (e.options.before_grid_step) e.options.before_grid_step(e.k, t_s);
    e.apply_operator_commands(t_s);
    e.mpc_sample(t_s);
    e.apply_events(t);
    e.agc_cycle(t_s);
    e.step_vpps(t_s);
    e.step_plant();
    ++e.k;
    e.record((e.k * e.tick).seconds());
}

void Engine::Impl::apply_operator_commands(double t_s) {
    if (!options.poll_commands) return;
    for (const auto& c : options.poll_commands()) {
        const std::string why = apply_command(c.command);
        ++operator_commands;
        auto entry = nlohmann::ordered_json{{"t_s", t_s}, {"kind", "operator"}};
        entry["command"] = nlohmann::ordered_json::parse(c.text, nullptr, false);
        entry["applied"] = why.empty();
        if (!why.empty()) entry["why"] = why;
        log.add(std::move(entry), fmt::format("t = {:.2f} s: operator {} {}{}", t_s, c.text,
                                              why.empty() ? "applied" : "refused: ", why));
    }
}

// An operator's command, applied at this instant before the controllers (docs/protocol.md,
// "Operator commands"); returns why it was refused, or "" when applied.
std::string Engine::Impl::apply_command(const OperatorCommand& c) {
    using Kind = OperatorCommand::Kind;
    if (!grid) return "the scenario has no grid";
    if (c.kind == Kind::kLoadStep) {
        const std::vector<int> rows = detail::load_rows(sc, grid->grid_case(), c.area, {});
        if (rows.empty()) return fmt::format("no area '{}'", c.area);
        grid->step_load(rows, c.delta_mw);
        return "";
    }
    if (c.kind == Kind::kAgcGain)
        return agc && agc->set_gain(c.area, c.ki_per_s) ? ""
                                                        : fmt::format("no AGC area '{}'", c.area);
    if (!mpc) return "the scenario has no MPC ([mpc] with controller = \"mpc\")";
    if (c.kind == Kind::kMpcTuning) return mpc->tune(c, *grid);
    return switch_controller(c.controller);
}

// The MPC hands its area to the AGC or takes it back: under AGC the dispatched machines return
// to the schedule plus their AGC share and the VPPs follow the AGC (or nothing); under the MPC
// a plan is made at once.
std::string Engine::Impl::switch_controller(Controller c) {
    const bool to_mpc = c == Controller::kMpc;
    if (!mpc->set_active(to_mpc)) return "";
    agc->set_residual(mpc->area(), to_mpc);
    setpoints.clear_agc_shares();
    if (!to_mpc) {
        setpoints.targets_mw() = mpc->schedule_mw();
        for (const int v : mpc->vpps()) vpps[static_cast<std::size_t>(v)].set_reference_mw(0.0);
    }
    assign_drivers();
    return "";
}

// A plan's step: its machines' targets, the references of the VPPs it drives, and the
// residual AGC from zero under it.
void Engine::Impl::apply_plan(const detail::PlanStep& step) {
    if (step.gen_target_mw) setpoints.targets_mw() = *step.gen_target_mw;
    for (const auto& [v, ref] : step.vpp_ref_mw)
        if (drivers[v] == VppDriver::kMpc) vpps[v].set_reference_mw(ref);
    agc->restart(mpc->area());
    setpoints.clear_agc_shares();
}

// The MPC, on what is measured at this instant (before its events): it learns of a
// disturbance from the meters, never from the event list.
void Engine::Impl::mpc_sample(double t_s) {
    if (!mpc) return;
    if (const auto step = mpc->sample(k, t_s, *grid, vpps, log)) apply_plan(*step);
}

void Engine::Impl::apply_events(core::SimTime t) {
    for (const auto& e : events) {
        if (e.at.us != t.us) continue;
        detail::apply_event(e, *grid);
        log.add({{"t_s", t.seconds()}, {"kind", to_string(e.kind)}, {"delta_mw", e.delta_mw}},
                fmt::format("t = {:.2f} s: {}", t.seconds(), to_string(e.kind)));
    }
}

void Engine::Impl::agc_cycle(double t_s) {
    if (!agc || k % agc_every != 0) return;
    agc_shares_mw.assign(vpps.size(), std::nullopt);
    agc->cycle(
        t_s, *grid, vpps, setpoints, [this](int area) { return ace_mw(area); }, agc_shares_mw, log);
    for (std::size_t v = 0; v < vpps.size(); ++v)
        if (agc_shares_mw[v] && drivers[v] == VppDriver::kAgc)
            vpps[v].follow_agc_share(*agc_shares_mw[v]);
}

void Engine::Impl::step_vpps(double t_s) {
    for (auto& v : vpps)
        if (k % v.period_ticks() == 0) v.step(t_s, grid.get());
}

// The MPC's machines move toward their targets at their ramp rates; then the network and
// the machines advance one step.
void Engine::Impl::step_plant() {
    if (!grid) return;
    if (mpc) setpoints.ramp(*grid, tick.seconds());
    grid->step();
    grid_metrics.add(*grid, tick.seconds(), [this](int area) { return ace_mw(area); });
}

void Engine::Impl::record(double t_end_s) {
    if (k % record_every == 0) timeseries->record(t_end_s, grid.get(), grid_metrics, vpps);
    if (live_every > 0 && k % live_every == 0) options.on_live_sample(live_sample(t_end_s));
    if (options.progress && k * 10 >= next_progress * steps) {
        fmt::print(stderr, "[{}] t = {:.0f} / {:.0f} s ({}%), wall {:.1f} s\n", sc.name, t_end_s,
                   sc.duration_s, next_progress * 10, wall_s());
        ++next_progress;
    }
}

nlohmann::ordered_json Engine::Impl::live_sample(double t_s) {
    using json = nlohmann::ordered_json;
    json j{{"t_s", t_s}};
    j["controller"] =
        mpc && mpc->active()
            ? "mpc"
            : to_string(sc.controller == Controller::kMpc ? Controller::kAgc : sc.controller);
    if (grid) {
        j["f_coi_hz"] = grid->f_coi_hz();
        auto& areas = j["area"] = json::object();
        for (int a = 0; a < static_cast<int>(grid->area_numbers().size()); ++a)
            areas[sc.area_name(grid->area_numbers()[static_cast<std::size_t>(a)])] = {
                {"f_hz", grid->area_f_hz(a)},
                {"ace_mw", ace_mw(a)},
                {"p_tie_mw", grid->p_tie_mw(a)}};
        auto& gens = j["gen_p_mw"] = json::object();
        for (int m = 0; m < grid->machines(); ++m)
            gens[grid->machine_name(m)] = grid->machine_pe_mw(m);
    }
    auto& vs = j["vpp"] = json::object();
    for (const auto& v : vpps) {
        const pem::VirtualBatteryReport& r = v.report();
        json& x = vs[v.name()] = {{"kind", to_string(v.spec().kind)}};
        pem::VirtualBatteryReport::fields(
            [&](const char* key, auto member, const pem::ReportFieldInfo& info) {
                if (info.live) x[key] = r.*member;
            });
        if (const auto sat = v.metrics().first_saturation_s())
            vs[v.name()]["first_saturation_s"] = *sat;
    }
    if (mpc) j["mpc"] = mpc->live_plan();
    auto& logged = j["events"] = json::array();
    for (; events_live < log.entries().size(); ++events_live)
        logged.push_back(log.entries()[events_live]);
    return j;
}

void Engine::Impl::write_summary(nlohmann::ordered_json& s) const {
    s["scenario"] = sc.name;
    s["controller"] = to_string(sc.controller);
    s["seed"] = sc.seed;
    s["duration_s"] = sc.duration_s;
    s["device_step_s"] = sc.device_step_s;
    if (grid) {
        s["grid_step_s"] = sc.grid.options.step_s;
        s["grid_model"] = to_string(sc.grid.model);
        grid_metrics.to_json(
            *grid, [&](int number) { return sc.area_name(number); }, s);
        s["events"] = log.entries();
        if (options.poll_commands) s["operator_commands"] = operator_commands;
    }
    if (mpc) mpc->write_summary(s["mpc"], *grid);
    for (const auto& v : vpps) {
        auto j = v.metrics().to_json();
        j["kind"] = to_string(v.spec().kind);
        j["devices"] = v.devices();
        if (v.spec().kind == VppKind::kFleet) {
            j["coordinator"] = pem::to_string(v.spec().vpp.coordinator.rule);
            j["offer_mw"] = v.spec().vpp.offer_mw;
        }
        if (const auto* classes = v.class_metrics()) j["classes"] = classes->to_json();
        s["vpp"][v.name()] = j;
    }
    // Wall-clock values: the only keys that may differ between two runs of one scenario.
    s["wall_s"] = wall_s();
    s["burn_in_wall_s"] = burn_in_wall_s;
    if (mpc) mpc->write_wall_clock(s["mpc"]);
}

RunResult Engine::finish(OutputDir& out) {
    Impl& e = *impl_;
    e.timeseries->close();
    e.write_summary(e.result.summary);
    if (e.options.finish_summary) e.options.finish_summary(e.result.summary);
    out.write_json("summary.json", e.result.summary);
    out.write_text("scenario.resolved.toml", resolved_toml(e.sc));
    return e.result;
}

RunResult run_scenario(const Scenario& scenario, OutputDir& out, const RunOptions& options) {
    Engine engine(scenario, options);
    engine.start(out);
    while (!engine.done()) {
        if (options.stop != nullptr && options.stop->load())
            throw core::Interrupted(scenario.name + ": run interrupted; no outputs written");
        engine.step();
    }
    return engine.finish(out);
}

}  // namespace packetgrid::sim
