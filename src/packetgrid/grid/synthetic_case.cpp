// SPDX-License-Identifier: MIT
#include "packetgrid/grid/synthetic_case.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"
#include "packetgrid/core/rng.hpp"
#include "packetgrid/grid/power_flow.hpp"

namespace packetgrid::grid {

namespace {

struct Point {
    double x, y;
};

double dist(Point a, Point b) {
    return std::hypot(a.x - b.x, a.y - b.y);
}

// Minimum spanning tree (Prim) plus the shortest remaining pairs up to `edges` lines.
std::vector<std::pair<int, int>> geometric_graph(const std::vector<Point>& p,
                                                 const std::vector<int>& ids,
                                                 int edges) {
    const std::size_t n = ids.size();
    std::vector<std::pair<int, int>> out;
    std::set<std::pair<int, int>> used;
    std::vector<bool> in(n, false);
    std::vector<double> best(n, 1e300);
    std::vector<std::size_t> from(n, 0);
    best[0] = 0.0;
    for (std::size_t k = 0; k < n; ++k) {
        std::size_t u = n;
        for (std::size_t j = 0; j < n; ++j)
            if (!in[j] && (u == n || best[j] < best[u])) u = j;
        in[u] = true;
        if (k > 0) {
            out.emplace_back(ids[from[u]], ids[u]);
            used.insert(std::minmax(ids[from[u]], ids[u]));
        }
        for (std::size_t j = 0; j < n; ++j) {
            const double d =
                dist(p[static_cast<std::size_t>(ids[u])], p[static_cast<std::size_t>(ids[j])]);
            if (!in[j] && d < best[j]) best[j] = d, from[j] = u;
        }
    }
    std::vector<std::tuple<double, int, int>> pairs;
    for (std::size_t a = 0; a < n; ++a)
        for (std::size_t b = a + 1; b < n; ++b)
            pairs.emplace_back(
                dist(p[static_cast<std::size_t>(ids[a])], p[static_cast<std::size_t>(ids[b])]),
                ids[a], ids[b]);
    std::sort(pairs.begin(), pairs.end());
    for (const auto& [d, a, b] : pairs) {
        if (static_cast<int>(out.size()) >= edges) break;
        if (used.insert(std::minmax(a, b)).second) out.emplace_back(a, b);
    }
    return out;
}

double ceil_to(double v, double step) {
    return std::ceil(v / step) * step;
}

}  // namespace

bool SyntheticCaseOptions::is_valid(core::Refusal* why) const {
    PG_CHECK_OPTION(why, internal_buses, internal_buses >= 20 && internal_buses < buses);
    PG_CHECK_OPTION(why, buses, buses - internal_buses >= 2 && buses <= 5000);
    PG_CHECK_OPTION(why, tie_lines, tie_lines >= 1 && tie_lines <= 10);
    PG_CHECK_OPTION(why, branches, branches >= buses - 1 + tie_lines && branches <= 4 * buses);
    PG_CHECK_OPTION(why, load_mw, load_mw > 0.0 && load_mw <= 5000.0);
    PG_CHECK_OPTION(why, renewable_fraction,
                    renewable_fraction >= 0.0 && renewable_fraction <= 0.8);
    PG_CHECK_OPTION(why, renewable_units,
                    renewable_units >= 1 && renewable_units < internal_buses / 2);
    return true;
}

SyntheticCase make_synthetic_case(const SyntheticCaseOptions& o) {
    core::require_valid(o, "case synth");
    core::RandomStream rng(o.seed, 0, 0, core::RngPurpose::kSyntheticCase);
    const int n = o.buses, ni = o.internal_buses, ne = n - ni;
    std::vector<Point> pos(static_cast<std::size_t>(n));
    for (int b = 0; b < n; ++b)
        pos[static_cast<std::size_t>(b)] =
            b < ni ? Point{rng.uniform(), rng.uniform()}
                   : Point{rng.uniform(1.4, 1.8), rng.uniform(0.2, 0.8)};
    std::vector<int> internal(static_cast<std::size_t>(ni)), external(static_cast<std::size_t>(ne));
    for (int b = 0; b < ni; ++b) internal[static_cast<std::size_t>(b)] = b;
    for (int b = 0; b < ne; ++b) external[static_cast<std::size_t>(b)] = ni + b;
    const int ext_lines = ne - 1 + std::max(1, ne / 3);
    const int int_lines = o.branches - o.tie_lines - ext_lines;

    SyntheticCase out;
    Case& c = out.grid;
    c.name = "synth161";
    c.base_mva = 100.0;
    for (int b = 0; b < n; ++b) {
        Bus bus;
        bus.number = b + 1;
        bus.area = b < ni ? 1 : 2;
        bus.base_kv = b < ni ? 115.0 : 345.0;
        bus.zone = bus.area;
        c.buses.push_back(bus);
    }
    auto add_line = [&](int a, int b, double x) {
        Branch br;
        br.f_bus = a + 1;
        br.t_bus = b + 1;
        br.x_pu = x;
        br.r_pu = x / 6.0;
        br.b_pu = 0.02 * x;
        c.branches.push_back(br);
    };
    // 115 kV lines: x grows with length; the external equivalent's network is stiffer.
    for (auto [a, b] : geometric_graph(pos, internal, int_lines))
        add_line(
            a, b,
            0.02 + 0.15 * dist(pos[static_cast<std::size_t>(a)], pos[static_cast<std::size_t>(b)]));
    for (auto [a, b] : geometric_graph(pos, external, ext_lines))
        add_line(a, b,
                 0.004 + 0.01 * dist(pos[static_cast<std::size_t>(a)],
                                     pos[static_cast<std::size_t>(b)]));
    // Ties: the internal buses farthest east, each to its nearest external bus.
    std::vector<int> east = internal;
    std::sort(east.begin(), east.end(), [&](int a, int b) {
        return pos[static_cast<std::size_t>(a)].x > pos[static_cast<std::size_t>(b)].x;
    });
    for (int t = 0; t < o.tie_lines; ++t) {
        const int a = east[static_cast<std::size_t>(t)];
        const int b = *std::min_element(external.begin(), external.end(), [&](int u, int v) {
            return dist(pos[static_cast<std::size_t>(a)], pos[static_cast<std::size_t>(u)]) <
                   dist(pos[static_cast<std::size_t>(a)], pos[static_cast<std::size_t>(v)]);
        });
        add_line(a, b, 0.03);
    }
    c.reindex();

    // Machines: g1 and g2 near the centre of the internal area, ext at the external hub.
    std::vector<int> by_centre = internal;
    std::sort(by_centre.begin(), by_centre.end(), [&](int a, int b) {
        return dist(pos[static_cast<std::size_t>(a)], {0.5, 0.5}) <
               dist(pos[static_cast<std::size_t>(b)], {0.5, 0.5});
    });
    const int g1_bus = by_centre[5], g2_bus = by_centre[0];
    out.battery_bus = by_centre[2] + 1;
    const int ext_bus = external.back();
    c.buses[static_cast<std::size_t>(ext_bus)].type = BusType::kRef;

    // Loads on 80 % of the internal buses, log-normal sizes scaled to the total.
    std::vector<double> w(static_cast<std::size_t>(ni), 0.0);
    double wsum = 0.0;
    for (int b = 0; b < ni; ++b) {
        if (rng.uniform() < 0.8) w[static_cast<std::size_t>(b)] = rng.lognormal(1.0, 0.6);
        wsum += w[static_cast<std::size_t>(b)];
    }
    double assigned = 0.0;
    int last_load = 0;
    for (int b = 0; b < ni; ++b) {
        const double pd =
            std::round(o.load_mw * w[static_cast<std::size_t>(b)] / wsum * 100.0) / 100.0;
        c.buses[static_cast<std::size_t>(b)].pd_mw = pd;
        c.buses[static_cast<std::size_t>(b)].qd_mvar = std::round(25.0 * pd) / 100.0;
        assigned += pd;
        if (pd > 0.0) last_load = b;
    }
    c.buses[static_cast<std::size_t>(last_load)].pd_mw +=
        std::round((o.load_mw - assigned) * 100.0) / 100.0;

    auto add_gen = [&](int bus, const std::string& name, const std::string& fuel, double pg,
                       double pmin, double pmax, double mbase, double ramp, double vg) {
        Generator g;
        g.bus = bus + 1;
        g.name = name;
        g.fuel = fuel;
        g.pg_mw = pg;
        g.pmin_mw = pmin;
        g.pmax_mw = pmax;
        g.mbase_mva = mbase;
        g.ramp_agc_mw_per_min = ramp;
        g.vg_pu = vg;
        g.qmax_mvar = 0.6 * mbase;
        g.qmin_mvar = -0.4 * mbase;
        c.generators.push_back(g);
        if (c.buses[static_cast<std::size_t>(bus)].type == BusType::kPq)
            c.buses[static_cast<std::size_t>(bus)].type = BusType::kPv;
    };
    const double ren_total = o.renewable_fraction * o.load_mw;
    const double g1_pg = 100.0, g2_pg = 150.0;
    // The REF machine's DC output equals the scheduled import (lossless network).
    add_gen(ext_bus, "ext", "ng", o.load_mw - ren_total - g1_pg - g2_pg, 0.0, 10000.0, 10000.0,
            600.0, 1.02);
    add_gen(g1_bus, "g1", "coal", g1_pg, 30.0, 150.0, 170.0, 15.0, 1.01);
    add_gen(g2_bus, "g2", "ng", g2_pg, 50.0, 250.0, 280.0, 20.0, 1.01);
    std::vector<int> ren_buses;
    for (int b : by_centre)
        if (b != g1_bus && b != g2_bus && b != out.battery_bus - 1 &&
            static_cast<int>(ren_buses.size()) < o.renewable_units && rng.uniform() < 0.3)
            ren_buses.push_back(b);
    std::vector<double> rw;
    double rsum = 0.0;
    for (std::size_t k = 0; k < ren_buses.size(); ++k)
        rsum += rw.emplace_back(rng.uniform(0.5, 1.5));
    double ren_assigned = 0.0;
    for (std::size_t k = 0; k < ren_buses.size(); ++k) {
        double pg = std::round(ren_total * rw[k] / rsum * 100.0) / 100.0;
        if (k + 1 == ren_buses.size()) pg = std::round((ren_total - ren_assigned) * 100.0) / 100.0;
        ren_assigned += pg;
        const bool wind = k % 5 < 3;
        add_gen(ren_buses[k], fmt::format("{}_{}", wind ? "wind" : "solar", k + 1),
                wind ? "wind" : "solar", pg, pg, pg, std::ceil(pg / 0.9), 0.0, 1.0);
    }
    // Polynomial costs ($/h), set so that the case's dispatch is its own DC OPF optimum: every
    // dispatchable machine's marginal cost 2 c2 P + c1 equals lambda = 40 $/MWh at its Pg (no
    // line binds there), so the OPF schedule P_G^r is the operating point the scenarios start
    // from. The external energy has the flattest curve, renewables are free.
    constexpr double kLambda = 40.0;
    for (const Generator& g : c.generators) {
        GenCost k;
        k.model = 2;
        auto marginal_at_dispatch = [&](double c2) {
            return std::vector<double>{c2, kLambda - 2.0 * c2 * g.pg_mw, 0.0};
        };
        if (g.name == "ext")
            k.coefficients = marginal_at_dispatch(0.01);
        else if (g.name == "g1")
            k.coefficients = marginal_at_dispatch(0.02);
        else if (g.name == "g2")
            k.coefficients = marginal_at_dispatch(0.015);
        else
            k.coefficients = {0.0, 0.0, 0.0};
        c.gencost.push_back(k);
    }
    // Fleet buses: the ten largest loads away from the battery.
    std::vector<int> loads;
    for (int b = 0; b < ni; ++b)
        if (c.buses[static_cast<std::size_t>(b)].pd_mw > 0.0 && b + 1 != out.battery_bus)
            loads.push_back(b);
    std::sort(loads.begin(), loads.end(), [&](int a, int b) {
        return c.buses[static_cast<std::size_t>(a)].pd_mw >
               c.buses[static_cast<std::size_t>(b)].pd_mw;
    });
    for (int k = 0; k < 10 && k < static_cast<int>(loads.size()); ++k)
        out.fleet_buses.push_back(loads[static_cast<std::size_t>(k)] + 1);
    std::sort(out.fleet_buses.begin(), out.fleet_buses.end());

    // Ratings from the base flows and the battery's transfer: 60 MW into the battery from
    // g2 or from the external machine (the REF bus, PTDF column zero).
    const DcPowerFlowResult flow = solve_dc_power_flow(c);
    const Eigen::MatrixXd h = make_ptdf(c);
    const int bb = c.bus_index(out.battery_bus), b2 = c.bus_index(g2_bus + 1);
    std::vector<double> sens(c.branches.size());
    for (std::size_t l = 0; l < c.branches.size(); ++l) {
        const auto li = static_cast<Eigen::Index>(l);
        sens[l] = std::max(std::abs(h(li, bb) - h(li, b2)), std::abs(h(li, bb)));
        const bool tie = c.buses[static_cast<std::size_t>(c.bus_index(c.branches[l].f_bus))].area !=
                         c.buses[static_cast<std::size_t>(c.bus_index(c.branches[l].t_bus))].area;
        double rate = ceil_to(1.5 * (std::abs(flow.pf_mw[l]) + 60.0 * sens[l]) + 20.0, 10.0);
        if (tie) rate = std::max(rate, 250.0);
        if (c.buses[static_cast<std::size_t>(c.bus_index(c.branches[l].f_bus))].area == 2 && !tie)
            rate = std::max(rate, 2000.0);
        c.branches[l].rate_a_mva = c.branches[l].rate_b_mva = c.branches[l].rate_c_mva = rate;
    }
    // A few heavily loaded lines far from the battery's path get tight ratings (10 % above
    // the base flow), so that the MPC's line limits have something to bind.
    std::vector<std::size_t> order(c.branches.size());
    for (std::size_t l = 0; l < order.size(); ++l) order[l] = l;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        return std::abs(flow.pf_mw[a]) > std::abs(flow.pf_mw[b]);
    });
    std::vector<int> tight;
    for (std::size_t l : order) {
        if (tight.size() >= 5) break;
        const Branch& br = c.branches[l];
        if (c.buses[static_cast<std::size_t>(c.bus_index(br.f_bus))].area != 1 ||
            c.buses[static_cast<std::size_t>(c.bus_index(br.t_bus))].area != 1)
            continue;
        if (sens[l] >= 0.02) continue;
        const double rate = ceil_to(1.1 * std::abs(flow.pf_mw[l]), 1.0);
        c.branches[l].rate_a_mva = c.branches[l].rate_b_mva = c.branches[l].rate_c_mva = rate;
        tight.push_back(static_cast<int>(l) + 1);
    }
    validate(c);

    // The checks the experiments rely on (docs/grid.md, "The synthetic 161-bus system").
    for (std::size_t l = 0; l < c.branches.size(); ++l)
        if (std::abs(flow.pf_mw[l]) + 60.0 * sens[l] > c.branches[l].rate_a_mva)
            throw core::SolverError(fmt::format(
                "case synth: branch row {} would bind on the battery's transfer", l + 1));
    const AcPowerFlowResult ac = solve_ac_power_flow(c);
    if (!ac.converged)
        throw core::SolverError(
            fmt::format("case synth (seed {}): the AC power flow does not converge", o.seed));
    // Store the AC solution as the case's voltages, as a solved MATPOWER case does.
    for (std::size_t b = 0; b < c.buses.size(); ++b) {
        c.buses[b].vm_pu = std::round(ac.vm_pu[b] * 1e6) / 1e6;
        c.buses[b].va_deg = std::round(ac.va_deg[b] * 1e4) / 1e4;
    }
    c.buses[static_cast<std::size_t>(ext_bus)].va_deg = 0.0;
    double vmin = 10.0, vmax = 0.0;
    for (double v : ac.vm_pu) vmin = std::min(vmin, v), vmax = std::max(vmax, v);
    std::string tight_list;
    for (int l : tight) tight_list += (tight_list.empty() ? "" : ", ") + std::to_string(l);
    std::string fleet_list;
    for (int b : out.fleet_buses)
        fleet_list += (fleet_list.empty() ? "" : ", ") + std::to_string(b);

    out.description = fmt::format(
        "SYNTH161  packetgrid's synthetic two-area system (a stand-in for the paper's VELCO case,\n"
        "which is not public). Generated by `packetgrid case synth --seed {}`; docs/grid.md says "
        "how.\n"
        "\n"
        "{} buses ({} internal in area 1, {} in the external equivalent, area 2), {} branches\n"
        "({} tie lines), {:.1f} MW of load, {:.1f} MW of it served by {} wind/solar units.\n"
        "Machines: ext (REF, bus {}, external equivalent), g1 (bus {}, droop only), g2 (bus {},\n"
        "AGC; 100 MW of room down, ramp 20 MW/min). Scheduled import {:.1f} MW.\n"
        "Grid battery bus: {}. PEM fleet buses: {}.\n"
        "Tight ratings (10 % above the base flow, off the battery's path): branch rows {}.\n"
        "AC power flow: converged in {} iterations, Vm {:.4f}..{:.4f} pu.\n"
        "License: generated data, MIT like the rest of packetgrid.",
        o.seed, n, ni, ne, c.branches.size(), o.tie_lines, o.load_mw, ren_total, ren_buses.size(),
        ext_bus + 1, g1_bus + 1, g2_bus + 1, o.load_mw - ren_total - g1_pg - g2_pg, out.battery_bus,
        fleet_list, tight_list, ac.iterations, vmin, vmax);
    return out;
}

}  // namespace packetgrid::grid
