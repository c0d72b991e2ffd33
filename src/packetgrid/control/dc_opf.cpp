// SPDX-License-Identifier: MIT
#include "packetgrid/control/dc_opf.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>

#include "packetgrid/control/interior_point.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/grid/power_flow.hpp"

namespace packetgrid::control {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
// Epigraph variables in k$/h, so that they are of the size of the powers (per unit).
constexpr double kCostUnit = 1000.0;
}  // namespace

DcOpfResult solve_dc_opf(const grid::Case& c, const QpSettings& settings) {
    const std::size_t ng = c.generators.size();
    if (c.gencost.size() < ng)
        throw core::ConfigError(fmt::format(
            "{}: a DC OPF needs mpc.gencost (one row per generator)", c.source.string()));
    const double base = c.base_mva;
    // Variables: P (per unit) for every generator, then one epigraph variable per
    // piecewise-linear cost.
    std::vector<int> epi(ng, -1);
    int n = static_cast<int>(ng);
    for (std::size_t g = 0; g < ng; ++g)
        if (c.gencost[g].model == 1) epi[g] = n++;
    std::vector<Eigen::Triplet<double>> hess, rows;
    std::vector<double> lo, hi;
    Eigen::VectorXd q = Eigen::VectorXd::Zero(n);
    double offset = 0.0;
    Eigen::VectorXd xl = Eigen::VectorXd::Constant(n, -kInf),
                    xu = Eigen::VectorXd::Constant(n, kInf);
    auto add_row = [&](double l, double u) {
        lo.push_back(l);
        hi.push_back(u);
        return static_cast<int>(lo.size()) - 1;
    };
    for (std::size_t g = 0; g < ng; ++g) {
        const auto& gen = c.generators[g];
        const auto& gc = c.gencost[g];
        const int i = static_cast<int>(g);
        if (!gen.in_service) {
            xl[i] = xu[i] = 0.0;
            continue;
        }
        xl[i] = gen.pmin_mw / base;
        xu[i] = gen.pmax_mw / base;
        if (gc.model == 2) {
            const auto& k = gc.coefficients;
            if (k.size() > 3)
                throw core::ConfigError(fmt::format(
                    "{}: gencost row {} is a polynomial of degree {}; a DC OPF here takes up to 2",
                    c.where(gc.line), g + 1, k.size() - 1));
            const double c2 = k.size() == 3 ? k[0] : 0.0;
            const double c1 = k.size() >= 2 ? k[k.size() - 2] : 0.0;
            const double c0 = k.empty() ? 0.0 : k.back();
            if (c2 < 0.0)
                throw core::ConfigError(
                    fmt::format("{}: gencost row {} is concave (c2 < 0)", c.where(gc.line), g + 1));
            if (c2 > 0.0) hess.emplace_back(i, i, 2.0 * c2 * base * base);
            q[i] = c1 * base;
            offset += c0;
        } else {
            // y >= y_k + m_k (P - x_k) for each segment: the epigraph of a convex curve.
            const auto& k = gc.coefficients;
            q[epi[g]] = kCostUnit;
            double last_slope = -kInf;
            for (std::size_t s = 0; s + 3 < k.size(); s += 2) {
                const double m = (k[s + 3] - k[s + 1]) / (k[s + 2] - k[s]);
                if (m < last_slope - 1e-12)
                    throw core::ConfigError(
                        fmt::format("{}: gencost row {} is not convex", c.where(gc.line), g + 1));
                last_slope = m;
                const int r = add_row((k[s + 1] - m * k[s]) / kCostUnit, kInf);
                rows.emplace_back(r, epi[g], 1.0);
                rows.emplace_back(r, i, -m * base / kCostUnit);
            }
        }
    }
    // Balance: generation = load + shunts + phase-shift injections.
    const auto dc = grid::make_dc_model(c);
    Eigen::VectorXd inj = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(c.buses.size()));
    for (std::size_t b = 0; b < c.buses.size(); ++b)
        inj[static_cast<Eigen::Index>(b)] = -(c.buses[b].pd_mw + c.buses[b].gs_mw) / base;
    inj -= dc.pbusinj;
    const int bal = add_row(-inj.sum(), -inj.sum());
    for (std::size_t g = 0; g < ng; ++g) rows.emplace_back(bal, static_cast<int>(g), 1.0);
    // Line limits through the PTDF (REF bus as slack): flow = PTDF (Cg P + inj) + pfinj.
    const Eigen::MatrixXd ptdf = grid::make_ptdf(c);
    const Eigen::VectorXd base_flow = ptdf * inj + dc.pfinj;
    for (std::size_t l = 0; l < c.branches.size(); ++l) {
        const auto& br = c.branches[l];
        if (!br.in_service || br.rate_a_mva <= 0.0) continue;
        const double f = br.rate_a_mva / base;
        const auto li = static_cast<Eigen::Index>(l);
        const int r = add_row(-f - base_flow[li], f - base_flow[li]);
        for (std::size_t g = 0; g < ng; ++g)
            rows.emplace_back(r, static_cast<int>(g), ptdf(li, c.bus_index(c.generators[g].bus)));
    }
    QpProblem qp;
    qp.p.resize(n, n);
    qp.p.setFromTriplets(hess.begin(), hess.end());
    qp.q = q;
    qp.offset = offset;
    qp.a.resize(static_cast<Eigen::Index>(lo.size()), n);
    qp.a.setFromTriplets(rows.begin(), rows.end());
    qp.l = Eigen::Map<const Eigen::VectorXd>(lo.data(), static_cast<Eigen::Index>(lo.size()));
    qp.u = Eigen::Map<const Eigen::VectorXd>(hi.data(), static_cast<Eigen::Index>(hi.size()));
    qp.x_lower = xl;
    qp.x_upper = xu;
    InteriorPointSolver ipm(settings);
    const auto r = ipm.solve(qp);
    DcOpfResult out;
    out.status = r.status;
    out.iterations = r.iterations;
    out.objective = r.objective;
    out.pg_mw.assign(ng, 0.0);
    if (r.x.size() == n)
        for (std::size_t g = 0; g < ng; ++g)
            out.pg_mw[g] = r.x[static_cast<Eigen::Index>(g)] * base;
    return out;
}

}  // namespace packetgrid::control
