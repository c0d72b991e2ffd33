// SPDX-License-Identifier: MIT
#include <fmt/format.h>

#include <Eigen/SparseLU>
#include <cmath>
#include <numbers>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/grid/power_flow.hpp"

namespace packetgrid::grid {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

int row_of(const Case& c, int bus) {
    return c.bus_index(bus);
}

// Buses solved for: every non-isolated bus that is not an island's reference.
struct Reduction {
    std::vector<int> unknown;   ///< bus rows solved for
    std::vector<int> position;  ///< bus row -> position in `unknown`, -1 otherwise
};

Reduction reduce(const Case& c, const Islands& islands) {
    Reduction r;
    r.position.assign(c.buses.size(), -1);
    std::vector<bool> is_ref(c.buses.size(), false);
    for (int b : islands.ref_bus) is_ref[static_cast<std::size_t>(b)] = true;
    for (std::size_t i = 0; i < c.buses.size(); ++i)
        if (islands.island_of_bus[i] >= 0 && !is_ref[i]) {
            r.position[i] = static_cast<int>(r.unknown.size());
            r.unknown.push_back(static_cast<int>(i));
        }
    return r;
}

Eigen::SparseMatrix<double> reduced_matrix(const Eigen::SparseMatrix<double>& bbus,
                                           const Reduction& r) {
    std::vector<Eigen::Triplet<double>> t;
    for (int k = 0; k < bbus.outerSize(); ++k)
        for (Eigen::SparseMatrix<double>::InnerIterator it(bbus, k); it; ++it) {
            const int i = r.position[static_cast<std::size_t>(it.row())];
            const int j = r.position[static_cast<std::size_t>(it.col())];
            if (i >= 0 && j >= 0) t.emplace_back(i, j, it.value());
        }
    const auto n = static_cast<Eigen::Index>(r.unknown.size());
    Eigen::SparseMatrix<double> m(n, n);
    m.setFromTriplets(t.begin(), t.end());
    return m;
}

void factor(Eigen::SparseLU<Eigen::SparseMatrix<double>>& lu,
            const Eigen::SparseMatrix<double>& m,
            const Case& c) {
    lu.compute(m);
    if (lu.info() != Eigen::Success)
        throw core::ConfigError(c.source.string() +
                                ": the DC network matrix is singular (a bus connected only "
                                "through zero-susceptance branches?)");
}

}  // namespace

DcModel make_dc_model(const Case& c) {
    const auto nb = static_cast<Eigen::Index>(c.buses.size());
    const auto nl = static_cast<Eigen::Index>(c.branches.size());
    DcModel m;
    m.b_pu.assign(c.branches.size(), 0.0);
    m.pfinj = Eigen::VectorXd::Zero(nl);
    m.pbusinj = Eigen::VectorXd::Zero(nb);
    std::vector<Eigen::Triplet<double>> bf, bbus;
    for (std::size_t l = 0; l < c.branches.size(); ++l) {
        const Branch& br = c.branches[l];
        if (!br.in_service) continue;
        if (br.x_pu == 0.0)
            throw core::ConfigError(fmt::format(
                "{}: branch row {} ({}-{}) has x = 0, but the DC model needs 1/x; give it a "
                "small reactance or take it out of service",
                c.where(br.line), l + 1, br.f_bus, br.t_bus));
        const double b = 1.0 / br.x_pu / br.tap_or_one();
        m.b_pu[l] = b;
        const int f = row_of(c, br.f_bus), t = row_of(c, br.t_bus);
        const auto li = static_cast<Eigen::Index>(l);
        bf.emplace_back(li, f, b);
        bf.emplace_back(li, t, -b);
        bbus.emplace_back(f, f, b);
        bbus.emplace_back(t, t, b);
        bbus.emplace_back(f, t, -b);
        bbus.emplace_back(t, f, -b);
        const double inj = -b * br.shift_deg * kDegToRad;
        m.pfinj[li] = inj;
        m.pbusinj[f] += inj;
        m.pbusinj[t] -= inj;
    }
    m.bf.resize(nl, nb);
    m.bf.setFromTriplets(bf.begin(), bf.end());
    m.bbus.resize(nb, nb);
    m.bbus.setFromTriplets(bbus.begin(), bbus.end());
    return m;
}

Islands find_islands(const Case& c) {
    const std::size_t nb = c.buses.size();
    std::vector<std::vector<int>> adj(nb);
    for (const Branch& br : c.branches) {
        if (!br.in_service) continue;
        const int f = row_of(c, br.f_bus), t = row_of(c, br.t_bus);
        adj[static_cast<std::size_t>(f)].push_back(t);
        adj[static_cast<std::size_t>(t)].push_back(f);
    }
    Islands is;
    is.island_of_bus.assign(nb, -1);
    std::vector<int> stack;
    for (std::size_t s = 0; s < nb; ++s) {
        if (is.island_of_bus[s] >= 0 || c.buses[s].type == BusType::kIsolated) continue;
        const int id = static_cast<int>(is.ref_bus.size());
        int ref = -1;
        std::vector<int> members;
        stack.assign(1, static_cast<int>(s));
        is.island_of_bus[s] = id;
        while (!stack.empty()) {
            const int b = stack.back();
            stack.pop_back();
            members.push_back(b);
            if (ref < 0 && c.buses[static_cast<std::size_t>(b)].type == BusType::kRef) ref = b;
            for (int n : adj[static_cast<std::size_t>(b)]) {
                auto& mark = is.island_of_bus[static_cast<std::size_t>(n)];
                if (mark < 0 && c.buses[static_cast<std::size_t>(n)].type != BusType::kIsolated) {
                    mark = id;
                    stack.push_back(n);
                }
            }
        }
        if (ref < 0) {
            std::string list;
            for (std::size_t k = 0; k < members.size() && k < 8; ++k)
                list += (k ? ", " : "") +
                        std::to_string(c.buses[static_cast<std::size_t>(members[k])].number);
            if (members.size() > 8) list += ", ...";
            throw core::ConfigError(fmt::format(
                "{}: an island of {} bus(es) ({}; bus row of the first: line {}) has no "
                "reference (type 3) bus",
                c.source.string(), members.size(), list,
                c.buses[static_cast<std::size_t>(members.front())].line));
        }
        is.ref_bus.push_back(ref);
    }
    return is;
}

DcPowerFlowResult solve_dc_power_flow(const Case& c) {
    const DcModel m = make_dc_model(c);
    const Islands islands = find_islands(c);
    const Reduction r = reduce(c, islands);
    const std::size_t nb = c.buses.size();

    Eigen::VectorXd p = -m.pbusinj;  // injections (per unit)
    for (std::size_t i = 0; i < nb; ++i)
        p[static_cast<Eigen::Index>(i)] -= (c.buses[i].pd_mw + c.buses[i].gs_mw) / c.base_mva;
    for (const Generator& g : c.generators)
        if (g.in_service) p[row_of(c, g.bus)] += g.pg_mw / c.base_mva;

    Eigen::VectorXd theta(static_cast<Eigen::Index>(nb));
    for (std::size_t i = 0; i < nb; ++i)
        theta[static_cast<Eigen::Index>(i)] = c.buses[i].va_deg * kDegToRad;
    Eigen::VectorXd rhs(static_cast<Eigen::Index>(r.unknown.size()));
    for (std::size_t k = 0; k < r.unknown.size(); ++k)
        rhs[static_cast<Eigen::Index>(k)] = p[r.unknown[k]];
    // Move the reference angles to the right-hand side.
    for (int col = 0; col < m.bbus.outerSize(); ++col) {
        if (r.position[static_cast<std::size_t>(col)] >= 0 ||
            islands.island_of_bus[static_cast<std::size_t>(col)] < 0)
            continue;
        for (Eigen::SparseMatrix<double>::InnerIterator it(m.bbus, col); it; ++it) {
            const int i = r.position[static_cast<std::size_t>(it.row())];
            if (i >= 0) rhs[i] -= it.value() * theta[col];
        }
    }
    if (!r.unknown.empty()) {
        Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
        factor(lu, reduced_matrix(m.bbus, r), c);
        const Eigen::VectorXd x = lu.solve(rhs);
        for (std::size_t k = 0; k < r.unknown.size(); ++k)
            theta[r.unknown[k]] = x[static_cast<Eigen::Index>(k)];
    }

    DcPowerFlowResult res;
    res.va_deg.resize(nb);
    for (std::size_t i = 0; i < nb; ++i)
        res.va_deg[i] = theta[static_cast<Eigen::Index>(i)] / kDegToRad;
    const Eigen::VectorXd flow = m.bf * theta + m.pfinj;
    res.pf_mw.resize(c.branches.size());
    for (std::size_t l = 0; l < c.branches.size(); ++l)
        res.pf_mw[l] = flow[static_cast<Eigen::Index>(l)] * c.base_mva;
    res.pg_mw.resize(c.generators.size());
    for (std::size_t g = 0; g < c.generators.size(); ++g)
        res.pg_mw[g] = c.generators[g].in_service ? c.generators[g].pg_mw : 0.0;
    // The first in-service generator at each REF bus takes the residual (runpf.m).
    const Eigen::VectorXd residual = m.bbus * theta - p;
    for (int ref : islands.ref_bus) {
        for (std::size_t g = 0; g < c.generators.size(); ++g) {
            if (c.generators[g].in_service && row_of(c, c.generators[g].bus) == ref) {
                res.pg_mw[g] += residual[ref] * c.base_mva;
                break;
            }
        }
    }
    return res;
}

Eigen::MatrixXd make_ptdf(const Case& c) {
    const DcModel m = make_dc_model(c);
    const Islands islands = find_islands(c);
    const Reduction r = reduce(c, islands);
    Eigen::MatrixXd h = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(c.branches.size()),
                                              static_cast<Eigen::Index>(c.buses.size()));
    if (r.unknown.empty()) return h;
    Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
    factor(lu, reduced_matrix(m.bbus, r), c);
    const auto n = static_cast<Eigen::Index>(r.unknown.size());
    const Eigen::MatrixXd x = lu.solve(Eigen::MatrixXd::Identity(n, n));
    // Scatter the reduced inverse back to bus columns, then multiply by Bf.
    Eigen::MatrixXd theta = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(c.buses.size()), n);
    for (Eigen::Index k = 0; k < n; ++k)
        theta.row(r.unknown[static_cast<std::size_t>(k)]) = x.row(k);
    const Eigen::MatrixXd hr = m.bf * theta;
    for (Eigen::Index k = 0; k < n; ++k) h.col(r.unknown[static_cast<std::size_t>(k)]) = hr.col(k);
    return h;
}

}  // namespace packetgrid::grid
