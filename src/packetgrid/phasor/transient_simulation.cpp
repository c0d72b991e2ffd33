// SPDX-License-Identifier: MIT
#include "packetgrid/phasor/transient_simulation.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/phasor/detail/simulation_impl.hpp"

namespace packetgrid::phasor {

using detail::CompiledPlant;
using detail::Complex;
using detail::zip_current;
using detail::ZipLoad;

void LoadModel::validate() const {
    for (const auto& [name, v] :
         {std::pair{"p_z", p_z}, std::pair{"p_i", p_i}, std::pair{"p_p", p_p},
          std::pair{"q_z", q_z}, std::pair{"q_i", q_i}, std::pair{"q_p", q_p}})
        if (!(v >= 0.0 && v <= 1.0))
            throw core::ConfigError(core::Refusal::of(name, fmt::format("{}", v), "0 <= x <= 1"));
    if (std::abs(p_z + p_i + p_p - 1.0) > 1e-9)
        throw core::ConfigError(
            core::Refusal::of("p_z + p_i + p_p", fmt::format("{}", p_z + p_i + p_p), "sum == 1"));
    if (std::abs(q_z + q_i + q_p - 1.0) > 1e-9)
        throw core::ConfigError(
            core::Refusal::of("q_z + q_i + q_p", fmt::format("{}", q_z + q_i + q_p), "sum == 1"));
    if (!(constant_power_floor_pu > 0.0 && constant_power_floor_pu <= 1.0))
        throw core::ConfigError(core::Refusal::of(
            "constant_power_floor_pu", fmt::format("{}", constant_power_floor_pu), "0 < x <= 1"));
}

LoadModel parse_load_model(const std::string& s, const std::string& what) {
    LoadModel m;
    if (s == "z") return m;
    if (s.rfind("zip:", 0) != 0)
        throw core::ConfigError(
            fmt::format("{} {}: give z or zip:PZ,PI,PP[,QZ,QI,QP] (fractions)", what, s));
    std::vector<double> v;
    std::size_t pos = 4;
    while (pos <= s.size()) {
        const std::size_t comma = std::min(s.find(',', pos), s.size());
        const std::string part = s.substr(pos, comma - pos);
        std::size_t used = 0;
        double x = 0.0;
        try {
            x = std::stod(part, &used);
        } catch (const std::exception&) {
            used = 0;
        }
        if (used != part.size() || part.empty())
            throw core::ConfigError(fmt::format("{} {}: '{}' is not a number", what, s, part));
        v.push_back(x);
        pos = comma + 1;
    }
    if (v.size() != 3 && v.size() != 6)
        throw core::ConfigError(
            fmt::format("{} {}: give three fractions (P, and Q alike) or six", what, s));
    m.p_z = v[0], m.p_i = v[1], m.p_p = v[2];
    m.q_z = v.size() == 6 ? v[3] : v[0];
    m.q_i = v.size() == 6 ? v[4] : v[1];
    m.q_p = v.size() == 6 ? v[5] : v[2];
    try {
        m.validate();
    } catch (const core::ConfigError& e) {
        throw core::ConfigError(fmt::format("{} {}: {}", what, s, e.what()));
    }
    return m;
}

void TransientOptions::validate() const {
    auto refuse = [](const char* key, double v, const char* rule) {
        throw core::ConfigError(core::Refusal::of(key, fmt::format("{}", v), rule));
    };
    if (!(step_s >= 1e-5 && step_s <= 0.5)) refuse("step_s", step_s, "1e-5 <= step_s <= 0.5");
    if (!(newton_tolerance > 0.0 && newton_tolerance <= 1e-2))
        refuse("newton_tolerance", newton_tolerance, "0 < newton_tolerance <= 1e-2");
    if (max_newton_iterations < 2 || max_newton_iterations > 1000)
        refuse("max_newton_iterations", max_newton_iterations,
               "2 <= max_newton_iterations <= 1000");
    if (refresh_after_iterations < 1)
        refuse("refresh_after_iterations", refresh_after_iterations,
               "refresh_after_iterations >= 1");
    if (!(frequency_hz >= 1.0 && frequency_hz <= 1000.0))
        refuse("frequency_hz", frequency_hz, "1 <= frequency_hz <= 1000");
    loads.validate();
}

TransientSimulation::TransientSimulation(const grid::Case& c,
                                         const DynamicModels& models,
                                         const TransientOptions& options,
                                         const std::vector<double>& injection_mw)
    : impl_(std::make_unique<Impl>(c, models, options, injection_mw)) {
    for (const ToggleEvent& tg : models.toggles) {
        Event e;
        e.kind = Event::Kind::kToggleBranch;
        e.t_s = tg.t_s;
        e.branch = tg.branch;
        const grid::Branch& br = c.branches[static_cast<std::size_t>(tg.branch)];
        e.label = fmt::format("toggle branch {}-{} '{}' (Line_{})", br.f_bus, br.t_bus, br.circuit,
                              tg.branch);
        add_event(e);
    }
}

TransientSimulation::~TransientSimulation() = default;

namespace {

// What an event names must exist; throws core::ConfigError naming the event otherwise.
void check_event(const Event& e, const grid::Case& c, const std::vector<CompiledPlant>& plants) {
    auto refuse = [&](const std::string& what) {
        throw core::ConfigError(fmt::format("event '{}' at t = {} s: {}", e.label, e.t_s, what));
    };
    const bool branch_event =
        e.kind == Event::Kind::kToggleBranch || e.kind == Event::Kind::kTripBranch;
    if (branch_event && (e.branch < 0 || e.branch >= static_cast<int>(c.branches.size())))
        refuse("no such branch");
    const bool bus_event = e.kind == Event::Kind::kFaultOn || e.kind == Event::Kind::kFaultOff ||
                           e.kind == Event::Kind::kLoadStep;
    if (bus_event && (e.bus < 0 || e.bus >= static_cast<int>(c.buses.size())))
        refuse("no such bus");
    if (e.kind == Event::Kind::kFaultOn && !(std::abs(Complex(e.r_pu, e.x_pu)) > 0.0))
        refuse("a fault needs a non-zero impedance (R, X in pu; 1e-4 is near bolted)");
    if (e.kind == Event::Kind::kTripGenerator &&
        std::none_of(plants.begin(), plants.end(),
                     [&](const CompiledPlant& p) { return p.model.generator == e.generator; }))
        refuse("no machine of the dynamic data is that generator");
}

}  // namespace

void TransientSimulation::add_event(const Event& e) {
    Impl& s = *impl_;
    if (!(e.t_s > s.t) || !std::isfinite(e.t_s))
        throw core::ConfigError(fmt::format(
            "event '{}' at t = {} s: events must come after the current time", e.label, e.t_s));
    check_event(e, s.c, s.plants);
    const auto pos = std::upper_bound(s.pending.begin(), s.pending.end(), e,
                                      [](const Event& a, const Event& b) { return a.t_s < b.t_s; });
    s.pending.insert(pos, e);
}

void TransientSimulation::advance_to(double t_end, const std::function<void()>& on_sample) {
    Impl& s = *impl_;
    const double h = s.opt.step_s;
    const double eps = 1e-9 * h;
    while (s.t < t_end - eps) {
        const double next_event =
            s.pending.empty() ? std::numeric_limits<double>::infinity() : s.pending.front().t_s;
        double target = std::min(s.t + h, t_end);
        if (next_event < target + eps) target = next_event;
        if (t_end - target < eps) target = t_end;
        // A full step is exactly h (t + h - t is not), so the Jacobian's h stays the same.
        const double dt = std::abs(target - s.t - h) < eps ? h : target - s.t;
        s.step(dt);
        s.t = target;  // exact, not accumulated
        if (on_sample) on_sample();
        bool any = false;
        while (!s.pending.empty() && s.pending.front().t_s <= s.t + eps) {
            s.apply(s.pending.front());
            s.pending.erase(s.pending.begin());
            any = true;
        }
        if (any) {
            s.resolve_network();
            if (on_sample) on_sample();
        }
    }
}

void TransientSimulation::apply_now(const std::vector<Event>& events) {
    for (const Event& e : events) check_event(e, impl_->c, impl_->plants);
    for (const Event& e : events) impl_->apply(e);
    impl_->resolve_network();
}

void TransientSimulation::set_injection_mw(int bus_row, double p_mw) {
    impl_->injection_pu[static_cast<std::size_t>(bus_row)] = p_mw / impl_->c.base_mva;
}

void TransientSimulation::set_power_reference_mw(int m, double p_mw) {
    CompiledPlant& p = impl_->plants[static_cast<std::size_t>(m)];
    const double pu = p_mw / (p.scale * impl_->c.base_mva);
    std::visit([pu](auto& governor) { governor.set_power_reference(pu); }, p.model.governor);
}

double TransientSimulation::inertia_mws(int m) const {
    const CompiledPlant& p = impl_->plants[static_cast<std::size_t>(m)];
    return p.two_h_s * p.scale * impl_->c.base_mva;
}

double TransientSimulation::load_mw(int k) const {
    const Impl& s = *impl_;
    const auto ku = static_cast<std::size_t>(k);
    const double v2 = s.v_r(k) * s.v_r(k) + s.v_i(k) * s.v_i(k);
    double p = s.load_y[ku].real() * v2;
    for (const ZipLoad& l : s.zip) {
        if (l.bus != k) continue;
        double ir = 0, ii = 0;
        zip_current(l, s.opt.loads.constant_power_floor_pu, s.v_r(k), s.v_i(k), ir, ii);
        p -= ir * s.v_r(k) + ii * s.v_i(k);
    }
    p += s.opt.load_damping * s.coi_dw() * s.load_p0_pu[ku];
    return p * s.c.base_mva;
}

double TransientSimulation::shunt_mw(int k) const {
    const Impl& s = *impl_;
    return s.c.buses[static_cast<std::size_t>(k)].gs_mw *
           (s.v_r(k) * s.v_r(k) + s.v_i(k) * s.v_i(k));
}

double TransientSimulation::branch_flow_mw(int branch) const {
    const Impl& s = *impl_;
    const grid::Branch& br = s.c.branches[static_cast<std::size_t>(branch)];
    const int f = s.c.bus_index(br.f_bus), t = s.c.bus_index(br.t_bus);
    return s.net->branch_flow(branch, Complex(s.v_r(f), s.v_i(f)), Complex(s.v_r(t), s.v_i(t)))
               .real() *
           s.c.base_mva;
}

double TransientSimulation::time_s() const {
    return impl_->t;
}
const SolverStats& TransientSimulation::stats() const {
    return impl_->stats;
}
const std::vector<Event>& TransientSimulation::applied_events() const {
    return impl_->applied;
}
int TransientSimulation::machine_count() const {
    return static_cast<int>(impl_->plants.size());
}
const std::string& TransientSimulation::machine_name(int m) const {
    return impl_->plants[static_cast<std::size_t>(m)].model.name;
}
int TransientSimulation::machine_generator(int m) const {
    return impl_->plants[static_cast<std::size_t>(m)].model.generator;
}
double TransientSimulation::delta_rad(int m) const {
    return impl_->z[impl_->first_state[static_cast<std::size_t>(m)]];
}
double TransientSimulation::omega_pu(int m) const {
    return impl_->z[impl_->first_state[static_cast<std::size_t>(m)] + 1];
}
double TransientSimulation::pe_mw(int m) const {
    const auto& p = impl_->plants[static_cast<std::size_t>(m)];
    return impl_->monitors[static_cast<std::size_t>(m)].pe * p.scale * impl_->c.base_mva;
}
double TransientSimulation::qe_mvar(int m) const {
    const auto& p = impl_->plants[static_cast<std::size_t>(m)];
    return impl_->monitors[static_cast<std::size_t>(m)].qe * p.scale * impl_->c.base_mva;
}
double TransientSimulation::pm_mw(int m) const {
    const auto& p = impl_->plants[static_cast<std::size_t>(m)];
    return impl_->monitors[static_cast<std::size_t>(m)].tm * p.scale * impl_->c.base_mva;
}
double TransientSimulation::efd_pu(int m) const {
    return impl_->monitors[static_cast<std::size_t>(m)].vf;
}
bool TransientSimulation::machine_in_service(int m) const {
    return impl_->plants[static_cast<std::size_t>(m)].in_service;
}
int TransientSimulation::bus_count() const {
    return impl_->nb;
}
double TransientSimulation::vm_pu(int k) const {
    return std::hypot(impl_->v_r(k), impl_->v_i(k));
}
double TransientSimulation::va_rad(int k) const {
    return std::atan2(impl_->v_i(k), impl_->v_r(k));
}

}  // namespace packetgrid::phasor
