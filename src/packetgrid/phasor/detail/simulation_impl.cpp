// SPDX-License-Identifier: MIT
#include "packetgrid/phasor/detail/simulation_impl.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <unsupported/Eigen/AutoDiff>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/grid/power_flow.hpp"
#include "packetgrid/phasor/detail/plant_init.hpp"

namespace packetgrid::phasor {

using detail::CompiledPlant;
using detail::Complex;
using detail::kMaxPlantLocals;
using detail::kMaxPlantStates;
using detail::zip_current;
using detail::ZipLoad;

namespace {

using Derivatives = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxPlantLocals, 1>;
using Dual = Eigen::AutoDiffScalar<Derivatives>;

double derivative(const Dual& d, int k) {
    return d.derivatives().size() > k ? d.derivatives()[k] : 0.0;
}

}  // namespace

TransientSimulation::Impl::Impl(const grid::Case& cs,
                                const DynamicModels& models,
                                const TransientOptions& o,
                                const std::vector<double>& injection_mw)
    : c(cs), opt(o) {
    opt.validate();
    c.reindex();
    nb = static_cast<int>(c.buses.size());
    injection_pu.assign(static_cast<std::size_t>(nb), 0.0);
    if (!injection_mw.empty()) {
        if (injection_mw.size() != c.buses.size())
            throw core::ConfigError(
                fmt::format("{} injections for {} buses", injection_mw.size(), c.buses.size()));
        for (int k = 0; k < nb; ++k)
            injection_pu[static_cast<std::size_t>(k)] =
                injection_mw[static_cast<std::size_t>(k)] / c.base_mva;
    }
    initialize(models);
    build_pattern();
    accept();
}

void TransientSimulation::Impl::initialize(const DynamicModels& models) {
    grid::Case pf_case = c;  // the injections enter the power flow as negative load
    for (int k = 0; k < nb; ++k)
        pf_case.buses[static_cast<std::size_t>(k)].pd_mw -=
            injection_pu[static_cast<std::size_t>(k)] * c.base_mva;
    grid::AcPowerFlowOptions pfo;
    pfo.enforce_q_limits = opt.enforce_q_limits;
    const grid::AcPowerFlowResult pf = grid::solve_ac_power_flow(pf_case, pfo);
    if (!pf.converged)
        throw core::ConfigError(fmt::format(
            "{}: the AC power flow does not converge (largest mismatch {:.3g} pu after {} "
            "iterations); a transient simulation needs a steady state to start from",
            c.source.string(), pf.max_mismatch_pu, pf.iterations));
    const grid::Islands islands = grid::find_islands(c);
    bus_isolated.resize(static_cast<std::size_t>(nb));
    Eigen::VectorXcd v(nb);
    v0.resize(static_cast<std::size_t>(nb));
    for (int k = 0; k < nb; ++k) {
        const auto ku = static_cast<std::size_t>(k);
        bus_isolated[ku] = islands.island_of_bus[ku] < 0;
        v[k] = std::polar(pf.vm_pu[ku], pf.va_deg[ku] * std::numbers::pi / 180.0);
        v0[ku] = pf.vm_pu[ku];
    }
    net = std::make_unique<detail::Network>(c);
    // Loads: the constant-impedance part into the network, the rest as ZIP devices.
    load_y.assign(static_cast<std::size_t>(nb), 0.0);
    fault_y.assign(static_cast<std::size_t>(nb), 0.0);
    load_p0_pu.assign(static_cast<std::size_t>(nb), 0.0);
    injections.resize(static_cast<std::size_t>(nb));
    const LoadModel& lm = opt.loads;
    for (int k = 0; k < nb; ++k) {
        const grid::Bus& b = c.buses[static_cast<std::size_t>(k)];
        injections[static_cast<std::size_t>(k)] = {k, v0[static_cast<std::size_t>(k)], 0, 0, 0, 0};
        load_p0_pu[static_cast<std::size_t>(k)] = b.pd_mw / c.base_mva;
        if (b.pd_mw == 0.0 && b.qd_mvar == 0.0) continue;
        const double p = b.pd_mw / c.base_mva, q = b.qd_mvar / c.base_mva;
        const double vm = v0[static_cast<std::size_t>(k)];
        load_y[static_cast<std::size_t>(k)] = Complex(lm.p_z * p, -lm.q_z * q) / (vm * vm);
        if (!lm.all_impedance())
            zip.push_back({k, vm, lm.p_i * p, lm.q_i * q, lm.p_p * p, lm.q_p * q});
    }
    for (const PlantModel& pm : models.plants)
        plants.push_back(detail::compile_plant(pm, c, opt.frequency_hz));
    for (int g : models.static_generators) {
        if (!c.generators[static_cast<std::size_t>(g)].in_service) continue;
        PlantModel pm;
        pm.generator = g;
        pm.machine = StaticSource{};
        pm.name = c.generators[static_cast<std::size_t>(g)].name;
        plants.push_back(detail::compile_plant(pm, c, opt.frequency_hz));
    }
    nx = 0;
    for (const CompiledPlant& p : plants) {
        first_state.push_back(nx);
        nx += p.n_states;
    }
    n = nx + 2 * nb;
    z = Eigen::VectorXd::Zero(n);
    for (std::size_t i = 0; i < plants.size(); ++i) {
        CompiledPlant& p = plants[i];
        const auto g = static_cast<std::size_t>(p.model.generator);
        const Complex s(pf.pg_mw[g] / c.base_mva, pf.qg_mvar[g] / c.base_mva);
        detail::initialize_plant(p, v[p.bus], s, z.data() + first_state[i]);
    }
    pinned.assign(plants.size(), {});
    for (std::size_t i = 0; i < plants.size(); ++i) {
        // A static source the power flow put at a reactive limit starts held there, its
        // voltage set-point the generator's (it takes over if the voltage comes back).
        CompiledPlant& p = plants[i];
        const auto g = static_cast<std::size_t>(p.model.generator);
        auto* source = std::get_if<StaticSource>(&p.model.machine);
        if (source == nullptr || !pf.at_q_limit[g]) continue;
        source->v_set_pu = c.generators[g].vg_pu;
        const double mid = 0.5 * (p.windup[0].lo + p.windup[0].hi);
        pinned[i][0] = z[first_state[i]] > mid ? 1 : -1;
    }
    for (int k = 0; k < nb; ++k) {
        z[nx + 2 * k] = v[k].real();
        z[nx + 2 * k + 1] = v[k].imag();
    }
    monitors.resize(plants.size());
    refresh_injections();
    rebuild_network();
    z_prev = z;
    f_prev = Eigen::VectorXd::Zero(nx);
    stats.unknowns = n;
    check_steady_state();
}

// Steady state: every derivative and every bus's current balance must vanish. A model whose
// initialization is wrong shows here, not as a slow drift in the results.
void TransientSimulation::Impl::check_steady_state() {
    eval_residual(0.0);
    double worst = 0.0;
    int worst_row = -1;
    // The largest magnitude, a value that is not a number counting as infinitely large.
    auto consider = [&](double value, int row) {
        const double a =
            std::isfinite(value) ? std::abs(value) : std::numeric_limits<double>::infinity();
        if (a > worst || worst_row < 0) {
            worst = a;
            worst_row = row;
        }
    };
    for (std::size_t i = 0; i < plants.size(); ++i) {
        std::array<double, kMaxPlantStates> f{};
        double ir = 0, ii = 0;
        const CompiledPlant& p = plants[i];
        detail::plant_equations(p, z.data() + first_state[i], v_r(p.bus), v_i(p.bus), f.data(), ir,
                                ii);
        for (int w = 0; w < p.n_windup; ++w)
            if (pinned[i][static_cast<std::size_t>(w)] != 0)
                f[static_cast<std::size_t>(p.windup[static_cast<std::size_t>(w)].state)] = 0.0;
        for (int k = 0; k < p.n_states; ++k)
            consider(f[static_cast<std::size_t>(k)], first_state[i] + k);
    }
    for (int r = nx; r < n; ++r) consider(residual[r], r);
    if (worst > 1e-6)
        throw core::SolverError(fmt::format(
            "the initial point is not a steady state: {:.3g} pu in {} (a model's data or "
            "initialization is inconsistent)",
            worst, where(worst_row)));
}

void TransientSimulation::Impl::rebuild_network() {
    std::vector<Complex> extra(static_cast<std::size_t>(nb));
    for (std::size_t k = 0; k < extra.size(); ++k) extra[k] = load_y[k] + fault_y[k];
    net->rebuild(extra);
    jac_valid = false;
}

void TransientSimulation::Impl::build_pattern() {
    std::vector<Eigen::Triplet<double>> entries;
    for (std::size_t i = 0; i < plants.size(); ++i) {
        const int ns = plants[i].n_states, o = first_state[i], b = plants[i].bus;
        auto global = [&](int local) { return local < ns ? o + local : nx + 2 * b + (local - ns); };
        for (int r = 0; r < ns + 2; ++r)
            for (int col = 0; col < ns + 2; ++col)
                entries.emplace_back(global(r), global(col), 0.0);
    }
    const auto& y = net->ybus();
    for (int j = 0; j < y.outerSize(); ++j)
        for (Eigen::SparseMatrix<Complex>::InnerIterator it(y, j); it; ++it) {
            const int k = static_cast<int>(it.row());
            for (int a = 0; a < 2; ++a)
                for (int bb = 0; bb < 2; ++bb)
                    entries.emplace_back(nx + 2 * k + a, nx + 2 * j + bb, 0.0);
        }
    jac.resize(n, n);
    jac.setFromTriplets(entries.begin(), entries.end());
    jac.makeCompressed();
    stats.jacobian_nonzeros = jac.nonZeros();
    plant_slots.resize(plants.size());
    for (std::size_t i = 0; i < plants.size(); ++i) {
        const int ns = plants[i].n_states, o = first_state[i], b = plants[i].bus;
        auto global = [&](int local) { return local < ns ? o + local : nx + 2 * b + (local - ns); };
        plant_slots[i].clear();
        for (int r = 0; r < ns + 2; ++r)
            for (int col = 0; col < ns + 2; ++col)
                plant_slots[i].push_back(slot(global(r), global(col)));
    }
    y_slots.clear();
    for (int j = 0; j < y.outerSize(); ++j)
        for (Eigen::SparseMatrix<Complex>::InnerIterator it(y, j); it; ++it) {
            const int k = static_cast<int>(it.row());
            for (int a = 0; a < 2; ++a)
                for (int bb = 0; bb < 2; ++bb)
                    y_slots.push_back(slot(nx + 2 * k + a, nx + 2 * j + bb));
        }
    bus_diag_slots.clear();
    for (int k = 0; k < nb; ++k)
        for (int a = 0; a < 2; ++a)
            for (int bb = 0; bb < 2; ++bb)
                bus_diag_slots.push_back(slot(nx + 2 * k + a, nx + 2 * k + bb));
    klu.analyzePattern(jac);
}

int TransientSimulation::Impl::slot(int row, int col) const {
    const int* inner = jac.innerIndexPtr();
    const int begin = jac.outerIndexPtr()[col], end = jac.outerIndexPtr()[col + 1];
    const int* hit = std::lower_bound(inner + begin, inner + end, row);
    return static_cast<int>(hit - inner);
}

// The step's equations at z: for a state, the trapezoidal rule
//   T (x - x_prev) - h/2 (f(z) + f_prev) = 0   (T > 0),   f(z) = 0   (T = 0);
// a state at an anti-windup limit is held there; for a bus, the current balance
//   sum of injections - Y V = 0. With h = 0 the states stay and only the algebra is solved.
void TransientSimulation::Impl::eval_residual(double h) {
    residual.setZero(n);
    for (std::size_t i = 0; i < plants.size(); ++i) {
        const CompiledPlant& p = plants[i];
        const int o = first_state[i];
        std::array<double, kMaxPlantStates> f{};
        double ir = 0.0, ii = 0.0;
        if (p.in_service)
            detail::plant_equations(p, z.data() + o, v_r(p.bus), v_i(p.bus), f.data(), ir, ii);
        for (int k = 0; k < p.n_states; ++k) {
            const auto ku = static_cast<std::size_t>(k);
            const double tk = p.t_const[ku];
            double r;
            if (!p.in_service) {
                r = z[o + k] - z_prev[o + k];
            } else if (tk > 0.0) {
                r = tk * (z[o + k] - z_prev[o + k]) - 0.5 * h * (f[ku] + f_prev[o + k]);
            } else {
                r = f[ku];
            }
            residual[o + k] = r;
        }
        for (int w = 0; w < p.n_windup; ++w) {
            const int side = pinned[i][static_cast<std::size_t>(w)];
            if (side == 0) continue;
            const detail::WindupLimit& lim = p.windup[static_cast<std::size_t>(w)];
            residual[o + lim.state] = z[o + lim.state] - (side > 0 ? lim.hi : lim.lo);
        }
        residual[nx + 2 * p.bus] += ir;
        residual[nx + 2 * p.bus + 1] += ii;
    }
    for_each_zip([&](const ZipLoad& l) {
        double ir = 0, ii = 0;
        zip_current(l, opt.loads.constant_power_floor_pu, v_r(l.bus), v_i(l.bus), ir, ii);
        residual[nx + 2 * l.bus] += ir;
        residual[nx + 2 * l.bus + 1] += ii;
    });
    const auto& y = net->ybus();
    for (int j = 0; j < y.outerSize(); ++j) {
        const double vr = v_r(j), vi = v_i(j);
        for (Eigen::SparseMatrix<Complex>::InnerIterator it(y, j); it; ++it) {
            const int k = static_cast<int>(it.row());
            const double g = it.value().real(), b = it.value().imag();
            residual[nx + 2 * k] -= g * vr - b * vi;
            residual[nx + 2 * k + 1] -= b * vr + g * vi;
        }
    }
    for (int k = 0; k < nb; ++k)
        if (bus_isolated[static_cast<std::size_t>(k)]) {
            residual[nx + 2 * k] = z[nx + 2 * k] - z_prev[nx + 2 * k];
            residual[nx + 2 * k + 1] = z[nx + 2 * k + 1] - z_prev[nx + 2 * k + 1];
        }
}

void TransientSimulation::Impl::refresh_jacobian(double h) {
    double* val = jac.valuePtr();
    std::fill(val, val + jac.nonZeros(), 0.0);
    for (std::size_t i = 0; i < plants.size(); ++i) {
        const CompiledPlant& p = plants[i];
        const int ns = p.n_states, o = first_state[i], nl = ns + 2;
        const std::vector<int>& s = plant_slots[i];
        auto at = [&](int r, int col) -> double& {
            return val[s[static_cast<std::size_t>(r * nl + col)]];
        };
        if (!p.in_service) {
            for (int k = 0; k < ns; ++k) at(k, k) = 1.0;
            continue;
        }
        std::array<Dual, kMaxPlantStates> x, f;
        for (int k = 0; k < ns; ++k) x[static_cast<std::size_t>(k)] = Dual(z[o + k], nl, k);
        const Dual vr(v_r(p.bus), nl, ns), vi(v_i(p.bus), nl, ns + 1);
        Dual ir, ii;
        detail::plant_equations(p, x.data(), vr, vi, f.data(), ir, ii);
        for (int k = 0; k < ns; ++k) {
            const auto ku = static_cast<std::size_t>(k);
            const double tk = p.t_const[ku];
            for (int col = 0; col < nl; ++col) {
                const double d = derivative(f[ku], col);
                at(k, col) = tk > 0.0 ? (col == k ? tk : 0.0) - 0.5 * h * d : d;
            }
        }
        for (int w = 0; w < p.n_windup; ++w) {
            if (pinned[i][static_cast<std::size_t>(w)] == 0) continue;
            const int k = p.windup[static_cast<std::size_t>(w)].state;
            for (int col = 0; col < nl; ++col) at(k, col) = col == k ? 1.0 : 0.0;
        }
        for (int col = 0; col < nl; ++col) {
            at(ns, col) += derivative(ir, col);
            at(ns + 1, col) += derivative(ii, col);
        }
    }
    for_each_zip([&](const ZipLoad& l) {
        const Dual vr(v_r(l.bus), 2, 0), vi(v_i(l.bus), 2, 1);
        Dual ir, ii;
        zip_current(l, opt.loads.constant_power_floor_pu, vr, vi, ir, ii);
        const int* d = &bus_diag_slots[static_cast<std::size_t>(4 * l.bus)];
        val[d[0]] += derivative(ir, 0);
        val[d[1]] += derivative(ir, 1);
        val[d[2]] += derivative(ii, 0);
        val[d[3]] += derivative(ii, 1);
    });
    const auto& y = net->ybus();
    std::size_t q = 0;
    for (int j = 0; j < y.outerSize(); ++j)
        for (Eigen::SparseMatrix<Complex>::InnerIterator it(y, j); it; ++it, q += 4) {
            const double g = it.value().real(), b = it.value().imag();
            val[y_slots[q]] -= g;
            val[y_slots[q + 1]] += b;
            val[y_slots[q + 2]] -= b;
            val[y_slots[q + 3]] -= g;
        }
    for (int k = 0; k < nb; ++k) {
        if (!bus_isolated[static_cast<std::size_t>(k)]) continue;
        // An isolated bus keeps its voltage: identity rows (its only off-diagonal entries are
        // the explicit zeros of branches out of service).
        const int* d = &bus_diag_slots[static_cast<std::size_t>(4 * k)];
        val[d[0]] = 1.0;
        val[d[1]] = 0.0;
        val[d[2]] = 0.0;
        val[d[3]] = 1.0;
    }
    klu.factorize(jac);
    if (klu.info() != Eigen::Success)
        throw core::SolverError(fmt::format(
            "t = {:.6f} s: the Jacobian is singular (KLU could not factor it); is part of the "
            "network left without a source?",
            t));
    jac_valid = true;
    jac_h = h;
    ++stats.jacobian_refreshes;
}

std::string TransientSimulation::Impl::where(int row) const {
    if (row < 0) return "no equation";
    if (row >= nx) {
        const int k = (row - nx) / 2;
        return fmt::format("the {} current balance of bus {}",
                           (row - nx) % 2 == 0 ? "real" : "imaginary",
                           c.buses[static_cast<std::size_t>(k)].number);
    }
    for (std::size_t i = plants.size(); i-- > 0;)
        if (first_state[i] <= row)
            return fmt::format("machine {}'s {}", plants[i].model.name,
                               detail::state_name(plants[i], row - first_state[i]));
    return "an unknown equation";
}

void TransientSimulation::Impl::newton(double h, const char* what) {
    if (!jac_valid || jac_h != h) refresh_jacobian(h);
    bool fresh = true;
    int since_refresh = 0;
    double last_norm = std::numeric_limits<double>::infinity();
    for (int it = 0; it < opt.max_newton_iterations; ++it) {
        eval_residual(h);
        const Eigen::VectorXd dz = klu.solve(-residual);
        ++stats.newton_iterations;
        const double norm =
            dz.allFinite() ? dz.lpNorm<Eigen::Infinity>() : std::numeric_limits<double>::infinity();
        if (!std::isfinite(norm) || (!fresh && norm > last_norm)) {
            // A stale Jacobian that no longer contracts: refresh at the current point.
            if (fresh && !std::isfinite(norm)) break;
            refresh_jacobian(h);
            fresh = true;
            since_refresh = 0;
            last_norm = std::numeric_limits<double>::infinity();
            continue;
        }
        z += dz;
        if (norm < opt.newton_tolerance) return;
        last_norm = norm;
        if (++since_refresh >= opt.refresh_after_iterations) {
            refresh_jacobian(h);
            fresh = true;
            since_refresh = 0;
        } else {
            fresh = false;
        }
    }
    eval_residual(h);
    Eigen::Index worst = 0;
    const double m = residual.cwiseAbs().maxCoeff(&worst);
    throw core::SolverError(fmt::format(
        "Newton's method did not converge at t = {:.6f} s ({}, step {}): largest mismatch "
        "{:.3g} pu in {} after {} iterations",
        t + h, what, stats.steps + 1, m, where(static_cast<int>(worst)),
        opt.max_newton_iterations));
}

// Anti-windup: a state past its limit is put on it; one on its limit whose derivative
// points back inside is let go. Returns whether any changed (the step is then solved again).
bool TransientSimulation::Impl::update_limits() {
    bool changed = false;
    for (std::size_t i = 0; i < plants.size(); ++i) {
        const CompiledPlant& p = plants[i];
        if (!p.in_service || p.n_windup == 0) continue;
        const int o = first_state[i];
        std::array<double, kMaxPlantStates> f{};
        double ir = 0, ii = 0;
        detail::plant_equations(p, z.data() + o, v_r(p.bus), v_i(p.bus), f.data(), ir, ii);
        for (int w = 0; w < p.n_windup; ++w) {
            const detail::WindupLimit& lim = p.windup[static_cast<std::size_t>(w)];
            int& side = pinned[i][static_cast<std::size_t>(w)];
            const double x = z[o + lim.state];
            const double fx = f[static_cast<std::size_t>(lim.state)];
            int next = side;
            if (side == 0 && x > lim.hi) next = 1;
            if (side == 0 && x < lim.lo) next = -1;
            if (side > 0 && fx < 0.0) next = 0;
            if (side < 0 && fx > 0.0) next = 0;
            if (next != side) {
                side = next;
                changed = true;
                ++stats.limit_changes;
                if (side != 0) z[o + lim.state] = side > 0 ? lim.hi : lim.lo;
            }
        }
    }
    if (changed) jac_valid = false;
    return changed;
}

// Centre-of-inertia speed deviation of the machines in service (infinite buses excluded).
double TransientSimulation::Impl::coi_dw() const {
    double num = 0.0, den = 0.0;
    for (std::size_t i = 0; i < plants.size(); ++i) {
        const CompiledPlant& p = plants[i];
        if (!p.in_service) continue;
        const double m = p.two_h_s * p.scale;
        num += m * (z[first_state[i] + 1] - 1.0);
        den += m;
    }
    return den > 0.0 ? num / den : 0.0;
}

// The injections with the loads' frequency term, D_L dw P_L0 of extra consumption per bus.
void TransientSimulation::Impl::refresh_injections() {
    const double dw = opt.load_damping > 0.0 ? coi_dw() : 0.0;
    for (std::size_t k = 0; k < injections.size(); ++k)
        injections[k].p_p = -(injection_pu[k] - opt.load_damping * dw * load_p0_pu[k]);
}

void TransientSimulation::Impl::step(double h) {
    refresh_injections();
    for (int pass = 0; pass < 4; ++pass) {
        newton(h, "a time step");
        if (!update_limits()) break;
    }
    t += h;
    ++stats.steps;
    accept();
}

// The derivatives at the accepted point, for the next step's trapezoid, and the monitors.
void TransientSimulation::Impl::accept() {
    for (std::size_t i = 0; i < plants.size(); ++i) {
        const CompiledPlant& p = plants[i];
        const int o = first_state[i];
        std::array<double, kMaxPlantStates> f{};
        double ir = 0, ii = 0;
        detail::PlantMonitor mon;
        detail::plant_equations(p, z.data() + o, v_r(p.bus), v_i(p.bus), f.data(), ir, ii, &mon);
        monitors[i] = p.in_service ? mon : detail::PlantMonitor{};
        for (int k = 0; k < p.n_states; ++k)
            f_prev[o + k] = p.in_service ? f[static_cast<std::size_t>(k)] : 0.0;
        for (int w = 0; w < p.n_windup; ++w)
            if (pinned[i][static_cast<std::size_t>(w)] != 0)
                f_prev[o + p.windup[static_cast<std::size_t>(w)].state] = 0.0;
    }
    z_prev = z;
}

void TransientSimulation::Impl::apply(const Event& e) {
    switch (e.kind) {
        case Event::Kind::kToggleBranch: {
            auto& s = net->branch_in_service();
            s[static_cast<std::size_t>(e.branch)] = !s[static_cast<std::size_t>(e.branch)];
            break;
        }
        case Event::Kind::kTripBranch:
            net->branch_in_service()[static_cast<std::size_t>(e.branch)] = false;
            break;
        case Event::Kind::kFaultOn:
            fault_y[static_cast<std::size_t>(e.bus)] += 1.0 / Complex(e.r_pu, e.x_pu);
            break;
        case Event::Kind::kFaultOff:
            fault_y[static_cast<std::size_t>(e.bus)] = 0.0;
            break;
        case Event::Kind::kTripGenerator:
            for (CompiledPlant& p : plants)
                if (p.model.generator == e.generator) p.in_service = false;
            break;
        case Event::Kind::kLoadStep: {
            const auto k = static_cast<std::size_t>(e.bus);
            const double dp = e.delta_mw / c.base_mva;
            load_y[k] += opt.loads.p_z * dp / (v0[k] * v0[k]);
            load_p0_pu[k] += dp;
            if (!opt.loads.all_impedance()) {
                auto it = std::find_if(zip.begin(), zip.end(),
                                       [&](const ZipLoad& l) { return l.bus == e.bus; });
                if (it == zip.end()) {
                    zip.push_back({e.bus, v0[k], 0, 0, 0, 0});
                    it = zip.end() - 1;
                }
                it->p_i += opt.loads.p_i * dp;
                it->p_p += opt.loads.p_p * dp;
            }
            break;
        }
    }
    rebuild_network();
    ++stats.events;
    applied.push_back(e);
    applied.back().t_s = t;
}

// After an event the algebraic variables jump with the network; the states do not (h = 0).
void TransientSimulation::Impl::resolve_network() {
    for (int pass = 0; pass < 4; ++pass) {
        newton(0.0, "the re-solution after an event");
        if (!update_limits()) break;
    }
    accept();
}

}  // namespace packetgrid::phasor
