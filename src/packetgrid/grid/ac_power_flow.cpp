// SPDX-License-Identifier: MIT
#include <Eigen/SparseLU>
#include <cmath>
#include <complex>
#include <numbers>
#include <utility>
#include <vector>

#include "packetgrid/grid/power_flow.hpp"

namespace packetgrid::grid {

namespace {

using Complex = std::complex<double>;
using SparseC = Eigen::SparseMatrix<Complex>;
constexpr double kDegToRad = std::numbers::pi / 180.0;

struct Admittance {
    SparseC ybus;
    // Per branch: from-end terms of the branch's two-port (makeYbus.m).
    std::vector<Complex> yff, yft;
};

}  // namespace

BranchAdmittance branch_admittance(const Branch& br) {
    const Complex ys = 1.0 / Complex(br.r_pu, br.x_pu);
    const Complex tap = std::polar(br.tap_or_one(), br.shift_deg * kDegToRad);
    const Complex ytt = ys + Complex(0.0, br.b_pu / 2.0);
    return {ytt / (tap * std::conj(tap)), -ys / std::conj(tap), -ys / tap, ytt};
}

namespace {

Admittance make_ybus(const Case& c) {
    const auto nb = static_cast<Eigen::Index>(c.buses.size());
    Admittance a;
    a.yff.assign(c.branches.size(), 0.0);
    a.yft.assign(c.branches.size(), 0.0);
    std::vector<Eigen::Triplet<Complex>> t;
    for (std::size_t l = 0; l < c.branches.size(); ++l) {
        const Branch& br = c.branches[l];
        if (!br.in_service) continue;
        const BranchAdmittance y = branch_admittance(br);
        a.yff[l] = y.yff;
        a.yft[l] = y.yft;
        const int f = c.bus_index(br.f_bus), to = c.bus_index(br.t_bus);
        t.emplace_back(f, f, y.yff);
        t.emplace_back(f, to, y.yft);
        t.emplace_back(to, f, y.ytf);
        t.emplace_back(to, to, y.ytt);
    }
    for (std::size_t i = 0; i < c.buses.size(); ++i) {
        const Bus& b = c.buses[i];
        if (b.gs_mw != 0.0 || b.bs_mvar != 0.0) {
            const auto k = static_cast<Eigen::Index>(i);
            t.emplace_back(k, k, Complex(b.gs_mw, b.bs_mvar) / c.base_mva);
        }
    }
    a.ybus.resize(nb, nb);
    a.ybus.setFromTriplets(t.begin(), t.end());
    return a;
}

// Each generator's reactive output from the solved voltages: the bus's net reactive
// injection plus its load, shared among the bus's machines in proportion to their ranges.
std::vector<double> generator_q_mvar(const Case& c,
                                     const Admittance& adm,
                                     const AcPowerFlowResult& r) {
    const auto nb = static_cast<Eigen::Index>(c.buses.size());
    Eigen::VectorXcd v(nb);
    for (Eigen::Index i = 0; i < nb; ++i)
        v[i] = std::polar(r.vm_pu[static_cast<std::size_t>(i)],
                          r.va_deg[static_cast<std::size_t>(i)] * kDegToRad);
    const Eigen::VectorXcd s = v.cwiseProduct((adm.ybus * v).conjugate());
    std::vector<double> q(c.generators.size(), 0.0);
    std::vector<double> range_sum(c.buses.size(), 0.0);
    std::vector<int> count(c.buses.size(), 0);
    std::vector<bool> finite(c.buses.size(), true);
    for (const Generator& g : c.generators) {
        if (!g.in_service) continue;
        const auto k = static_cast<std::size_t>(c.bus_index(g.bus));
        const double range = g.qmax_mvar - g.qmin_mvar;
        finite[k] = finite[k] && std::isfinite(range) && range > 0.0;
        range_sum[k] += range;
        ++count[k];
    }
    for (std::size_t g = 0; g < c.generators.size(); ++g) {
        const Generator& gen = c.generators[g];
        if (!gen.in_service) continue;
        const auto k = static_cast<std::size_t>(c.bus_index(gen.bus));
        const double total =
            s[static_cast<Eigen::Index>(k)].imag() * c.base_mva + c.buses[k].qd_mvar;
        q[g] = total * (finite[k] ? (gen.qmax_mvar - gen.qmin_mvar) / range_sum[k]
                                  : 1.0 / static_cast<double>(count[k]));
    }
    return q;
}

AcPowerFlowResult solve_unlimited(const Case& c, const AcPowerFlowOptions& options);

}  // namespace

AcPowerFlowResult solve_ac_power_flow(const Case& c, const AcPowerFlowOptions& options) {
    AcPowerFlowResult r = solve_unlimited(c, options);
    r.qg_mvar = generator_q_mvar(c, make_ybus(c), r);
    r.at_q_limit.assign(c.generators.size(), false);
    if (!options.enforce_q_limits || !r.converged) return r;
    // A machine at a limit leaves the flow as a fixed injection at a PQ bus; one whose bus
    // voltage has crossed its set-point since (above it at Qmax, below it at Qmin) comes
    // back, as PSS/E's PV-PQ switching does, so that the limits found are consistent.
    const Islands islands = find_islands(c);
    std::vector<bool> is_ref(c.buses.size(), false);
    for (int k : islands.ref_bus) is_ref[static_cast<std::size_t>(k)] = true;
    std::vector<int> side(c.generators.size(), 0);  // +1 at Qmax, -1 at Qmin
    for (std::size_t pass = 0; pass < 4 * c.generators.size() + 4; ++pass) {
        bool changed = false;
        for (std::size_t g = 0; g < c.generators.size(); ++g) {
            const Generator& gen = c.generators[g];
            const auto k = static_cast<std::size_t>(c.bus_index(gen.bus));
            if (!gen.in_service || is_ref[k] || c.buses[k].type != BusType::kPv) continue;
            int next = side[g];
            if (side[g] == 0 && r.qg_mvar[g] > gen.qmax_mvar + 1e-6) next = 1;
            if (side[g] == 0 && r.qg_mvar[g] < gen.qmin_mvar - 1e-6) next = -1;
            if (side[g] > 0 && r.vm_pu[k] > gen.vg_pu + 1e-9) next = 0;
            if (side[g] < 0 && r.vm_pu[k] < gen.vg_pu - 1e-9) next = 0;
            changed = changed || next != side[g];
            side[g] = next;
        }
        if (!changed) break;
        Case work = c;
        for (std::size_t g = 0; g < c.generators.size(); ++g) {
            if (side[g] == 0) continue;
            const Generator& gen = c.generators[g];
            const auto k = static_cast<std::size_t>(c.bus_index(gen.bus));
            work.generators[g].in_service = false;
            work.buses[k].pd_mw -= gen.pg_mw;
            work.buses[k].qd_mvar -= side[g] > 0 ? gen.qmax_mvar : gen.qmin_mvar;
        }
        r = solve_unlimited(work, options);
        r.qg_mvar = generator_q_mvar(work, make_ybus(work), r);
        for (std::size_t g = 0; g < c.generators.size(); ++g)
            if (side[g] != 0) {
                r.qg_mvar[g] = side[g] > 0 ? c.generators[g].qmax_mvar : c.generators[g].qmin_mvar;
                r.pg_mw[g] = c.generators[g].pg_mw;
            }
        if (!r.converged) break;
    }
    r.at_q_limit.assign(c.generators.size(), false);
    for (std::size_t g = 0; g < c.generators.size(); ++g) r.at_q_limit[g] = side[g] != 0;
    return r;
}

namespace {

// The specified injections (per unit) and the starting voltages: the case's, with each
// in-service generator's bus at the machine's set-point magnitude (runpf's V0).
struct Injections {
    Eigen::VectorXcd sbus, v0;
    std::vector<bool> has_gen;  ///< per bus: an in-service generator sits there
};

Injections injections_and_start(const Case& c) {
    const std::size_t nb = c.buses.size();
    Injections in;
    in.has_gen.assign(nb, false);
    in.sbus = Eigen::VectorXcd::Zero(static_cast<Eigen::Index>(nb));
    in.v0.resize(static_cast<Eigen::Index>(nb));
    for (std::size_t i = 0; i < nb; ++i) {
        const Bus& b = c.buses[i];
        in.v0[static_cast<Eigen::Index>(i)] = std::polar(b.vm_pu, b.va_deg * kDegToRad);
        in.sbus[static_cast<Eigen::Index>(i)] -= Complex(b.pd_mw, b.qd_mvar) / c.base_mva;
    }
    for (const Generator& g : c.generators) {
        if (!g.in_service) continue;
        const int k = c.bus_index(g.bus);
        in.has_gen[static_cast<std::size_t>(k)] = true;
        in.sbus[k] += Complex(g.pg_mw, g.qg_mvar) / c.base_mva;
        in.v0[k] = g.vg_pu * in.v0[k] / std::abs(in.v0[k]);
    }
    return in;
}

// The unknowns of newtonpf.m: the angle of every non-REF bus in an island (pvpq, first n_p
// entries of the state), then the magnitude of each PQ bus among them (pq). Bus types as
// runpf uses them: a PV bus without an in-service generator is PQ.
struct Unknowns {
    std::vector<int> pvpq, pq;
    std::vector<int> pos_pvpq, pos_pq;  ///< per bus: its position in pvpq / pq, or -1
    Eigen::Index n_p = 0, n = 0;
};

Unknowns newton_unknowns(const Case& c, const Islands& islands, const std::vector<bool>& has_gen) {
    const std::size_t nb = c.buses.size();
    std::vector<bool> is_ref(nb, false);
    for (int r : islands.ref_bus) is_ref[static_cast<std::size_t>(r)] = true;
    Unknowns u;
    u.pos_pvpq.assign(nb, -1);
    u.pos_pq.assign(nb, -1);
    for (std::size_t i = 0; i < nb; ++i) {
        if (islands.island_of_bus[i] < 0 || is_ref[i]) continue;
        const bool pv = c.buses[i].type == BusType::kPv && has_gen[i];
        u.pos_pvpq[i] = static_cast<int>(u.pvpq.size());
        u.pvpq.push_back(static_cast<int>(i));
        if (!pv) {
            u.pos_pq[i] = static_cast<int>(u.pq.size());
            u.pq.push_back(static_cast<int>(i));
        }
    }
    u.n_p = static_cast<Eigen::Index>(u.pvpq.size());
    u.n = u.n_p + static_cast<Eigen::Index>(u.pq.size());
    return u;
}

// The mismatch f of newtonpf.m (active at pvpq, reactive at pq) at v, with ibus = Ybus v;
// returns |f|_inf.
double mismatch(const SparseC& ybus,
                const Eigen::VectorXcd& sbus,
                const Unknowns& u,
                const Eigen::VectorXcd& v,
                Eigen::VectorXcd& ibus,
                Eigen::VectorXd& f) {
    ibus = ybus * v;
    for (Eigen::Index k = 0; k < u.n_p; ++k) {
        const int i = u.pvpq[static_cast<std::size_t>(k)];
        f[k] = (v[i] * std::conj(ibus[i]) - sbus[i]).real();
    }
    for (std::size_t k = 0; k < u.pq.size(); ++k) {
        const int i = u.pq[k];
        f[u.n_p + static_cast<Eigen::Index>(k)] = (v[i] * std::conj(ibus[i]) - sbus[i]).imag();
    }
    return u.n > 0 ? f.cwiseAbs().maxCoeff() : 0.0;
}

// Jacobian of S_i = V_i conj(sum_k Y_ik V_k) in polar coordinates (Va, Vm), as
// dSbus_dV.m's dS/dVa and dS/dVm restricted to the unknowns; `t` is a reused buffer.
Eigen::SparseMatrix<double> jacobian(const SparseC& ybus,
                                     const Unknowns& u,
                                     const Eigen::VectorXcd& v,
                                     const Eigen::VectorXcd& ibus,
                                     std::vector<Eigen::Triplet<double>>& t) {
    t.clear();
    auto add = [&](int bus_i, int bus_k, Complex ds_dva, Complex ds_dvm) {
        const int rp = u.pos_pvpq[static_cast<std::size_t>(bus_i)];
        const int rq = u.pos_pq[static_cast<std::size_t>(bus_i)];
        const int ca = u.pos_pvpq[static_cast<std::size_t>(bus_k)];
        const int cm = u.pos_pq[static_cast<std::size_t>(bus_k)];
        if (rp >= 0 && ca >= 0) t.emplace_back(rp, ca, ds_dva.real());
        if (rp >= 0 && cm >= 0) t.emplace_back(rp, u.n_p + cm, ds_dvm.real());
        if (rq >= 0 && ca >= 0) t.emplace_back(u.n_p + rq, ca, ds_dva.imag());
        if (rq >= 0 && cm >= 0) t.emplace_back(u.n_p + rq, u.n_p + cm, ds_dvm.imag());
    };
    const Complex j(0.0, 1.0);
    for (int k = 0; k < ybus.outerSize(); ++k)
        for (SparseC::InnerIterator it(ybus, k); it; ++it) {
            const int i = static_cast<int>(it.row());
            const Complex yv = it.value() * v[k];
            add(i, k, -j * v[i] * std::conj(yv), v[i] * std::conj(yv / std::abs(v[k])));
        }
    for (Eigen::Index k = 0; k < v.size(); ++k)
        add(static_cast<int>(k), static_cast<int>(k), j * v[k] * std::conj(ibus[k]),
            v[k] / std::abs(v[k]) * std::conj(ibus[k]));
    Eigen::SparseMatrix<double> jac(u.n, u.n);
    jac.setFromTriplets(t.begin(), t.end());
    return jac;
}

// v += the Newton step dx: angles of the pvpq buses, then magnitudes of the pq buses.
void apply_step(const Unknowns& u, const Eigen::VectorXd& dx, Eigen::VectorXcd& v) {
    for (Eigen::Index k = 0; k < u.n_p; ++k) {
        const int i = u.pvpq[static_cast<std::size_t>(k)];
        v[i] = std::polar(std::abs(v[i]), std::arg(v[i]) + dx[k]);
    }
    for (std::size_t k = 0; k < u.pq.size(); ++k) {
        const int i = u.pq[k];
        v[i] =
            std::polar(std::abs(v[i]) + dx[u.n_p + static_cast<Eigen::Index>(k)], std::arg(v[i]));
    }
}

// Newton-Raphson from v until the mismatch is below tolerance (newtonpf.m); stops early on
// a singular Jacobian or a mismatch that is not finite. Leaves ibus = Ybus v at the last v
// and sets the result's iterations, mismatch and convergence.
void newton_raphson(const SparseC& ybus,
                    const Eigen::VectorXcd& sbus,
                    const Unknowns& u,
                    const AcPowerFlowOptions& options,
                    Eigen::VectorXcd& v,
                    Eigen::VectorXcd& ibus,
                    AcPowerFlowResult& res) {
    Eigen::VectorXd f(u.n);
    Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
    std::vector<Eigen::Triplet<double>> t;
    res.max_mismatch_pu = mismatch(ybus, sbus, u, v, ibus, f);
    while (res.max_mismatch_pu > options.tolerance_pu && res.iterations < options.max_iterations) {
        const Eigen::SparseMatrix<double> jac = jacobian(ybus, u, v, ibus, t);
        // The pattern depends on the network only: analyzed once.
        if (res.iterations == 0) lu.analyzePattern(jac);
        lu.factorize(jac);
        if (lu.info() != Eigen::Success) break;
        const Eigen::VectorXd dx = lu.solve(-f);
        apply_step(u, dx, v);
        ++res.iterations;
        res.max_mismatch_pu = mismatch(ybus, sbus, u, v, ibus, f);
        if (!std::isfinite(res.max_mismatch_pu)) break;
    }
    res.converged = res.max_mismatch_pu <= options.tolerance_pu;
}

// The bus voltages in polar form and each in-service branch's from-end active flow.
void write_voltages_and_flows(const Case& c,
                              const Admittance& adm,
                              const Eigen::VectorXcd& v,
                              AcPowerFlowResult& res) {
    const std::size_t nb = c.buses.size();
    res.vm_pu.resize(nb);
    res.va_deg.resize(nb);
    for (std::size_t i = 0; i < nb; ++i) {
        res.vm_pu[i] = std::abs(v[static_cast<Eigen::Index>(i)]);
        res.va_deg[i] = std::arg(v[static_cast<Eigen::Index>(i)]) / kDegToRad;
    }
    res.pf_mw.assign(c.branches.size(), 0.0);
    for (std::size_t l = 0; l < c.branches.size(); ++l) {
        const Branch& br = c.branches[l];
        if (!br.in_service) continue;
        const Complex vf = v[c.bus_index(br.f_bus)], vt = v[c.bus_index(br.t_bus)];
        res.pf_mw[l] = (vf * std::conj(adm.yff[l] * vf + adm.yft[l] * vt)).real() * c.base_mva;
    }
}

// Each machine's scheduled output, except that each island's first machine at its REF bus
// takes the residual: the bus's injection plus its load less the other machines there
// (pfsoln.m).
void write_active_outputs(const Case& c,
                          const Islands& islands,
                          const Eigen::VectorXcd& v,
                          const Eigen::VectorXcd& ibus,
                          AcPowerFlowResult& res) {
    res.pg_mw.resize(c.generators.size());
    for (std::size_t g = 0; g < c.generators.size(); ++g)
        res.pg_mw[g] = c.generators[g].in_service ? c.generators[g].pg_mw : 0.0;
    for (int ref : islands.ref_bus) {
        const Complex s = v[ref] * std::conj(ibus[ref]);
        double others = -c.buses[static_cast<std::size_t>(ref)].pd_mw / c.base_mva;
        int first = -1;
        for (std::size_t g = 0; g < c.generators.size(); ++g) {
            if (!c.generators[g].in_service || c.bus_index(c.generators[g].bus) != ref) continue;
            if (first < 0)
                first = static_cast<int>(g);
            else
                others += c.generators[g].pg_mw / c.base_mva;
        }
        if (first >= 0)
            res.pg_mw[static_cast<std::size_t>(first)] = (s.real() - others) * c.base_mva;
    }
}

AcPowerFlowResult solve_unlimited(const Case& c, const AcPowerFlowOptions& options) {
    const Islands islands = find_islands(c);
    const Admittance adm = make_ybus(c);
    Injections in = injections_and_start(c);
    const Unknowns u = newton_unknowns(c, islands, in.has_gen);
    AcPowerFlowResult res;
    Eigen::VectorXcd v = std::move(in.v0), ibus;
    newton_raphson(adm.ybus, in.sbus, u, options, v, ibus, res);
    write_voltages_and_flows(c, adm, v, res);
    write_active_outputs(c, islands, v, ibus, res);
    return res;
}

}  // namespace

}  // namespace packetgrid::grid
