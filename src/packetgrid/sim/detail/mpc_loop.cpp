// SPDX-License-Identifier: MIT
#include "packetgrid/sim/detail/mpc_loop.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>

#include "packetgrid/control/dc_opf.hpp"
#include "packetgrid/core/errors.hpp"

namespace packetgrid::sim::detail {

namespace {

enum class ScheduleSource { kDcOpf, kInitialDispatch };

double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    const std::size_t h = v.size() / 2;
    return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

}  // namespace

struct MpcLoop::State {
    const Scenario* sc = nullptr;
    std::unique_ptr<control::MpcController> mpc;
    int area = 0;
    int area_number = 0;
    std::int64_t every = 0;  // base steps per sample
    bool off_thread = false;
    bool active = true;  // an operator may hand the area back to its AGC and take it again
    bool solve_now = false;
    std::vector<int> machines;        // dispatched machines, in the controller's order
    std::vector<int> vpps;            // dispatched VPPs (their ports)
    std::vector<double> schedule_mw;  // P_G^r per dispatched machine
    ScheduleSource schedule_source = ScheduleSource::kDcOpf;
    double schedule_objective = 0.0;  // $/h, the OPF's
    control::MpcPlan plan;
    bool has_plan = false;
    int plan_age = 0;                       // samples since the plan was made
    double plan_t_s = 0.0;                  // when it was applied
    std::future<control::MpcPlan> solving;  // the solve in flight (off_thread)
    std::vector<double> solve_ms;
    std::int64_t samples_skipped = 0;
    int fallbacks = 0, retried = 0, max_rounds = 0, max_line_rows = 0;
    double max_balance_slack_mw = 0.0;
};

namespace {

// c_G of Eq. (1a) for a machine: the scenario's, else its gencost quadratic coefficient.
double deviation_cost(const Scenario& sc, const grid::GridModel& g, int m, std::size_t gi) {
    const auto& gc = g.grid_case();
    for (const auto& [name, c] : sc.mpc.deviation_cost)
        if (name == g.machine_name(m)) return c;
    if (gi < gc.gencost.size() && gc.gencost[gi].model == 2 &&
        gc.gencost[gi].coefficients.size() >= 3)
        return gc.gencost[gi].coefficients[gc.gencost[gi].coefficients.size() - 3];
    return 0.0;
}

}  // namespace

MpcLoop::MpcLoop(const Scenario& sc,
                 const grid::GridModel& g,
                 const std::vector<VppPort>& vpps,
                 core::SimTime tick,
                 bool off_thread)
    : s_(std::make_unique<State>()) {
    auto& s = *s_;
    s.sc = &sc;
    s.off_thread = off_thread;
    s.area_number = -1;
    for (int n : g.area_numbers())
        if (sc.area_name(n) == sc.mpc.area) s.area_number = n;
    if (s.area_number < 0)
        sc.refuse("mpc", "area", core::value_text(sc.mpc.area), "an area of the grid");
    s.area = g.area_index(s.area_number);
    s.every = core::steps_per(core::SimTime::from_seconds(sc.mpc.options.sample_s), tick);
    if (s.every <= 0)
        sc.refuse("mpc", "sample_s", core::value_text(sc.mpc.options.sample_s),
                  "a whole number of grid steps");
    const auto& gc = g.grid_case();
    std::vector<control::MpcGenerator> gens;
    std::vector<std::size_t> opf_generator;  // case generator row of each dispatched machine
    for (int m = 0; m < g.machines(); ++m) {
        if (g.machine_area(m) != s.area) continue;
        const auto& gen = g.machine_generator(m);
        const auto gi = static_cast<std::size_t>(&gen - gc.generators.data());
        const double cost = deviation_cost(sc, g, m, gi);
        // The case's quadratic coefficient, or the scenario's: one of them must be positive.
        if (!(cost > 0.0))
            sc.refuse("mpc.deviation_cost", g.machine_name(m), core::value_text(cost),
                      "c > 0 ($/h per MW^2) for a machine the MPC dispatches, from the case's "
                      "gencost or given here");
        gens.push_back({g.machine_name(m), gc.bus_index(gen.bus), gen.pmin_mw, gen.pmax_mw,
                        gen.ramp_agc_mw_per_min, cost});
        s.machines.push_back(m);
        opf_generator.push_back(gi);
    }
    for (const auto& entry : sc.mpc.deviation_cost)
        if (std::none_of(gens.begin(), gens.end(),
                         [&](const auto& x) { return x.name == entry.first; }))
            sc.refuse("mpc.deviation_cost", entry.first, core::value_text(entry.second),
                      "a machine the MPC dispatches (in its area)");
    // The schedule P_G^r (docs/mpc.md): the case's DC OPF with its own costs. A case without
    // costs (deviation costs from the scenario) keeps its initial dispatch.
    if (gc.gencost.empty()) {
        s.schedule_source = ScheduleSource::kInitialDispatch;
    } else {
        const control::DcOpfResult opf = control::solve_dc_opf(gc);
        if (opf.status != control::QpStatus::kSolved)
            sc.refuse("grid", "case", core::value_text(sc.grid.case_file),
                      fmt::format("a case whose DC OPF, the MPC's schedule, solves (it ended {})",
                                  control::to_string(opf.status)));
        s.schedule_objective = opf.objective;
        for (std::size_t gi : opf_generator) s.schedule_mw.push_back(opf.pg_mw[gi]);
    }
    std::vector<control::MpcVpp> mv;
    for (std::size_t v = 0; v < vpps.size(); ++v) {
        const auto& buses = vpps[v].spec().buses;
        const bool in_area = std::all_of(buses.begin(), buses.end(), [&](int bus) {
            const int row = gc.bus_index(bus);
            return row >= 0 && gc.buses[static_cast<std::size_t>(row)].area == s.area_number;
        });
        if (!in_area) continue;
        mv.push_back(vpps[v].mpc_vpp(gc));
        s.vpps.push_back(static_cast<int>(v));
    }
    s.mpc =
        std::make_unique<control::MpcController>(control::make_mpc_network(gc, s.area_number),
                                                 std::move(gens), std::move(mv), sc.mpc.options);
}

MpcLoop::~MpcLoop() {
    if (s_ && s_->solving.valid()) s_->solving.wait();
}

int MpcLoop::area() const {
    return s_->area;
}

const std::vector<int>& MpcLoop::machines() const {
    return s_->machines;
}

const std::vector<int>& MpcLoop::vpps() const {
    return s_->vpps;
}

const std::vector<double>& MpcLoop::start(const grid::GridModel& g) {
    auto& s = *s_;
    if (s.schedule_source == ScheduleSource::kInitialDispatch)
        for (int m : s.machines) s.schedule_mw.push_back(g.machine_p_initial_mw(m));
    return s.schedule_mw;
}

const std::vector<double>& MpcLoop::schedule_mw() const {
    return s_->schedule_mw;
}

control::MpcInput MpcLoop::input(const grid::GridModel& g, const std::vector<VppPort>& vpps) const {
    const auto& s = *s_;
    control::MpcInput in;
    for (int m : s.machines) in.gen_p_mw.push_back(g.machine_p_ref_mw(m));
    in.gen_schedule_mw = s.schedule_mw;
    Eigen::VectorXd inj = g.metered_injection_mw();
    for (int v : s.vpps) {
        const VppPort& port = vpps[static_cast<std::size_t>(v)];
        in.vpps.push_back(port.mpc_state(s.sc->mpc.fleet_limit_fraction));
        port.add_baseline(inj, g.grid_case());
    }
    // Persistence: the forecast is flat at what is metered now.
    in.bus_injection_mw.push_back(std::move(inj));
    in.area_export_mw = g.p_tie_scheduled_mw(s.area);
    return in;
}

std::optional<PlanStep> MpcLoop::sample(std::int64_t k,
                                        double t_s,
                                        const grid::GridModel& g,
                                        const std::vector<VppPort>& vpps,
                                        EventLog& log) {
    auto& s = *s_;
    std::optional<PlanStep> applied;
    if (s.active && (k % s.every == 0 || s.solve_now)) {
        s.solve_now = false;
        control::MpcInput in = input(g, vpps);
        if (!s.off_thread) {
            applied = apply(s.mpc->solve(in), t_s, log);
        } else if (s.solving.valid()) {
            ++s.samples_skipped;
        } else {
            s.solving = std::async(std::launch::async, [ctl = s.mpc.get(), in = std::move(in)] {
                return ctl->solve(in);
            });
        }
    }
    if (s.solving.valid() &&
        s.solving.wait_for(std::chrono::seconds(0)) == std::future_status::ready)
        applied = apply(s.solving.get(), t_s, log);
    return applied;
}

std::optional<PlanStep> MpcLoop::apply(control::MpcPlan plan, double t_s, EventLog& log) {
    auto& s = *s_;
    s.solve_ms.push_back(plan.solve_ms);
    if (!s.active) return std::nullopt;  // the operator handed the area to AGC meanwhile
    s.retried += plan.retried;
    s.max_rounds = std::max(s.max_rounds, plan.lazy_rounds);
    s.max_line_rows = std::max(s.max_line_rows, plan.line_rows);
    for (const auto& why : plan.dropped)
        log.add({{"t_s", t_s}, {"kind", "mpc_vpp_dropped"}, {"why", why}},
                fmt::format("t = {:.0f} s: MPC dropped VPP {}", t_s, why));
    if (plan.ok()) {
        s.plan = std::move(plan);
        s.has_plan = true;
        s.plan_age = 0;
        s.plan_t_s = t_s;
        s.max_balance_slack_mw = std::max(s.max_balance_slack_mw, s.plan.balance_slack_mw);
    } else {
        // The previous plan, shifted one step (held at its last step when used up).
        ++s.fallbacks;
        ++s.plan_age;
        log.add(
            {{"t_s", t_s}, {"kind", "mpc_fallback"}, {"status", control::to_string(plan.status)}},
            "");
    }
    PlanStep out;
    if (s.has_plan) {
        const auto step = static_cast<std::size_t>(
            std::min<int>(s.plan_age, static_cast<int>(s.plan.gen_p_mw.size()) - 1));
        out.gen_target_mw = s.plan.gen_p_mw[step];
        for (std::size_t j = 0; j < s.vpps.size(); ++j)
            out.vpp_ref_mw.emplace_back(static_cast<std::size_t>(s.vpps[j]),
                                        s.plan.vpp_active[j] ? s.plan.vpp_p_mw[step][j] : 0.0);
    }
    return out;
}

std::string MpcLoop::tune(const OperatorCommand& c, const grid::GridModel& g) {
    auto& s = *s_;
    if (s.solving.valid()) s.solving.wait();  // the worker's controller is replaced
    control::MpcOptions o = s.mpc->options();
    if (c.horizon_steps) o.horizon_steps = *c.horizon_steps;
    if (c.throughput_cost_per_mw) o.throughput_cost_per_mw = *c.throughput_cost_per_mw;
    if (c.vpp_regularization) o.vpp_regularization = *c.vpp_regularization;
    if (c.balance_penalty_per_mw) o.balance_penalty_per_mw = *c.balance_penalty_per_mw;
    if (c.soc_penalty_per_mwh) o.soc_penalty_per_mwh = *c.soc_penalty_per_mwh;
    core::Refusal why;
    if (!o.is_valid(&why)) return why.message();
    s.mpc = std::make_unique<control::MpcController>(
        control::make_mpc_network(g.grid_case(), s.area_number), s.mpc->generators(), s.mpc->vpps(),
        o);
    s.solve_now = s.active;
    return "";
}

bool MpcLoop::set_active(bool active) {
    auto& s = *s_;
    if (active == s.active) return false;
    s.active = active;
    s.solve_now = active;
    return true;
}

bool MpcLoop::active() const {
    return s_->active;
}

nlohmann::ordered_json MpcLoop::live_plan() const {
    const auto& s = *s_;
    nlohmann::ordered_json j{{"active", s.active}, {"sample_s", s.mpc->options().sample_s}};
    if (!s.has_plan || !s.active) return j;
    j["plan_t_s"] = s.plan_t_s;
    auto& vpps = j["vpp"] = nlohmann::ordered_json::object();
    for (std::size_t v = 0; v < s.mpc->vpps().size(); ++v) {
        if (!s.plan.vpp_active[v]) continue;
        auto& p = vpps[s.mpc->vpps()[v].name];
        p["p_mw"] = nlohmann::ordered_json::array();
        p["e_mwh"] = nlohmann::ordered_json::array();
        for (std::size_t k = 0; k < s.plan.vpp_p_mw.size(); ++k) {
            p["p_mw"].push_back(s.plan.vpp_p_mw[k][v]);
            p["e_mwh"].push_back(s.plan.vpp_e_mwh[k][v]);
        }
    }
    return j;
}

void MpcLoop::write_summary(nlohmann::ordered_json& m, const grid::GridModel& g) const {
    const auto& s = *s_;
    const auto& spec = s.sc->mpc;
    m["area"] = spec.area;
    m["backend"] = control::to_string(spec.options.backend);
    m["sample_s"] = spec.options.sample_s;
    m["horizon_steps"] = spec.options.horizon_steps;
    const bool opf = s.schedule_source == ScheduleSource::kDcOpf;
    m["schedule"] = opf ? "dc_opf" : "initial_dispatch";
    if (opf) m["schedule_objective"] = s.schedule_objective;
    for (std::size_t k = 0; k < s.machines.size(); ++k)
        m["schedule_mw"][g.machine_name(s.machines[k])] = s.schedule_mw[k];
    m["solves"] = s.solve_ms.size();
    if (s.off_thread) m["samples_skipped"] = s.samples_skipped;
    m["fallbacks"] = s.fallbacks;
    m["ipopt_retries"] = s.retried;
    m["lazy_rounds_max"] = s.max_rounds;
    m["line_rows_max"] = s.max_line_rows;
    m["balance_slack_max_mw"] = s.max_balance_slack_mw;
}

void MpcLoop::write_wall_clock(nlohmann::ordered_json& m) const {
    const auto& v = s_->solve_ms;
    m["solve_ms_median"] = median(v);
    m["solve_ms_max"] = v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
}

}  // namespace packetgrid::sim::detail
