// SPDX-License-Identifier: MIT
#include <Eigen/SparseLU>
#include <cmath>
#include <complex>
#include <numbers>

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

AcPowerFlowResult solve_unlimited(const Case& c, const AcPowerFlowOptions& options) {
    const Islands islands = find_islands(c);
    const Admittance adm = make_ybus(c);
    const std::size_t nb = c.buses.size();

    // Bus types as runpf uses them: a PV bus without an in-service generator is PQ.
    std::vector<bool> has_gen(nb, false);
    Eigen::VectorXcd sbus = Eigen::VectorXcd::Zero(static_cast<Eigen::Index>(nb));
    Eigen::VectorXcd v(static_cast<Eigen::Index>(nb));
    for (std::size_t i = 0; i < nb; ++i) {
        const Bus& b = c.buses[i];
        v[static_cast<Eigen::Index>(i)] = std::polar(b.vm_pu, b.va_deg * kDegToRad);
        sbus[static_cast<Eigen::Index>(i)] -= Complex(b.pd_mw, b.qd_mvar) / c.base_mva;
    }
    for (const Generator& g : c.generators) {
        if (!g.in_service) continue;
        const int k = c.bus_index(g.bus);
        has_gen[static_cast<std::size_t>(k)] = true;
        sbus[k] += Complex(g.pg_mw, g.qg_mvar) / c.base_mva;
        v[k] = g.vg_pu * v[k] / std::abs(v[k]);
    }
    std::vector<bool> is_ref(nb, false);
    for (int r : islands.ref_bus) is_ref[static_cast<std::size_t>(r)] = true;
    std::vector<int> pvpq, pq;
    std::vector<int> pos_pvpq(nb, -1), pos_pq(nb, -1);
    for (std::size_t i = 0; i < nb; ++i) {
        if (islands.island_of_bus[i] < 0 || is_ref[i]) continue;
        const bool pv = c.buses[i].type == BusType::kPv && has_gen[i];
        pos_pvpq[i] = static_cast<int>(pvpq.size());
        pvpq.push_back(static_cast<int>(i));
        if (!pv) {
            pos_pq[i] = static_cast<int>(pq.size());
            pq.push_back(static_cast<int>(i));
        }
    }
    const auto n_p = static_cast<Eigen::Index>(pvpq.size());
    const auto n = n_p + static_cast<Eigen::Index>(pq.size());

    AcPowerFlowResult res;
    Eigen::VectorXcd ibus;
    Eigen::VectorXd f(n);
    auto mismatch = [&] {
        ibus = adm.ybus * v;
        for (Eigen::Index k = 0; k < n_p; ++k) {
            const int i = pvpq[static_cast<std::size_t>(k)];
            f[k] = (v[i] * std::conj(ibus[i]) - sbus[i]).real();
        }
        for (std::size_t k = 0; k < pq.size(); ++k) {
            const int i = pq[k];
            f[n_p + static_cast<Eigen::Index>(k)] = (v[i] * std::conj(ibus[i]) - sbus[i]).imag();
        }
        return n > 0 ? f.cwiseAbs().maxCoeff() : 0.0;
    };

    Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
    std::vector<Eigen::Triplet<double>> t;
    res.max_mismatch_pu = mismatch();
    while (res.max_mismatch_pu > options.tolerance_pu && res.iterations < options.max_iterations) {
        // Jacobian of S_i = V_i conj(sum_k Y_ik V_k) in polar coordinates (Va, Vm).
        t.clear();
        auto add = [&](int bus_i, int bus_k, Complex ds_dva, Complex ds_dvm) {
            const int rp = pos_pvpq[static_cast<std::size_t>(bus_i)];
            const int rq = pos_pq[static_cast<std::size_t>(bus_i)];
            const int ca = pos_pvpq[static_cast<std::size_t>(bus_k)];
            const int cm = pos_pq[static_cast<std::size_t>(bus_k)];
            if (rp >= 0 && ca >= 0) t.emplace_back(rp, ca, ds_dva.real());
            if (rp >= 0 && cm >= 0) t.emplace_back(rp, n_p + cm, ds_dvm.real());
            if (rq >= 0 && ca >= 0) t.emplace_back(n_p + rq, ca, ds_dva.imag());
            if (rq >= 0 && cm >= 0) t.emplace_back(n_p + rq, n_p + cm, ds_dvm.imag());
        };
        const Complex j(0.0, 1.0);
        for (int k = 0; k < adm.ybus.outerSize(); ++k)
            for (SparseC::InnerIterator it(adm.ybus, k); it; ++it) {
                const int i = static_cast<int>(it.row());
                const Complex yv = it.value() * v[k];
                add(i, k, -j * v[i] * std::conj(yv), v[i] * std::conj(yv / std::abs(v[k])));
            }
        for (std::size_t i = 0; i < nb; ++i) {
            const auto k = static_cast<Eigen::Index>(i);
            add(static_cast<int>(i), static_cast<int>(i), j * v[k] * std::conj(ibus[k]),
                v[k] / std::abs(v[k]) * std::conj(ibus[k]));
        }
        Eigen::SparseMatrix<double> jac(n, n);
        jac.setFromTriplets(t.begin(), t.end());
        if (res.iterations == 0) lu.analyzePattern(jac);
        lu.factorize(jac);
        if (lu.info() != Eigen::Success) break;
        const Eigen::VectorXd dx = lu.solve(-f);
        for (Eigen::Index k = 0; k < n_p; ++k) {
            const int i = pvpq[static_cast<std::size_t>(k)];
            v[i] = std::polar(std::abs(v[i]), std::arg(v[i]) + dx[k]);
        }
        for (std::size_t k = 0; k < pq.size(); ++k) {
            const int i = pq[k];
            v[i] =
                std::polar(std::abs(v[i]) + dx[n_p + static_cast<Eigen::Index>(k)], std::arg(v[i]));
        }
        ++res.iterations;
        res.max_mismatch_pu = mismatch();
        if (!std::isfinite(res.max_mismatch_pu)) break;
    }
    res.converged = res.max_mismatch_pu <= options.tolerance_pu;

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
    return res;
}

}  // namespace

}  // namespace packetgrid::grid
