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

std::size_t row(int bus_row) {
    return static_cast<std::size_t>(bus_row);
}

// The buses' positions (area 1 on the unit square, the external equivalent east of it) and
// the two areas' bus rows.
struct Layout {
    std::vector<Point> pos;
    std::vector<int> internal, external;
    double distance(int a, int b) const { return dist(pos[row(a)], pos[row(b)]); }
};

Layout place_buses(const SyntheticCaseOptions& o, core::RandomStream& rng) {
    const int n = o.buses, ni = o.internal_buses, ne = n - ni;
    Layout layout;
    layout.pos.resize(row(n));
    for (int b = 0; b < n; ++b)
        layout.pos[row(b)] = b < ni ? Point{rng.uniform(), rng.uniform()}
                                    : Point{rng.uniform(1.4, 1.8), rng.uniform(0.2, 0.8)};
    layout.internal.resize(row(ni));
    layout.external.resize(row(ne));
    for (int b = 0; b < ni; ++b) layout.internal[row(b)] = b;
    for (int b = 0; b < ne; ++b) layout.external[row(b)] = ni + b;
    return layout;
}

void add_buses(Case& c, const SyntheticCaseOptions& o) {
    for (int b = 0; b < o.buses; ++b) {
        Bus bus;
        bus.number = b + 1;
        bus.area = b < o.internal_buses ? 1 : 2;
        bus.base_kv = b < o.internal_buses ? 115.0 : 345.0;
        bus.zone = bus.area;
        c.buses.push_back(bus);
    }
}

void add_line(Case& c, int a, int b, double x_pu) {
    Branch br;
    br.f_bus = a + 1;
    br.t_bus = b + 1;
    br.x_pu = x_pu;
    br.r_pu = x_pu / 6.0;
    br.b_pu = 0.02 * x_pu;
    c.branches.push_back(br);
}

// Each area's geometric graph, then the ties: the internal buses farthest east, each to its
// nearest external bus.
void add_lines(Case& c, const SyntheticCaseOptions& o, const Layout& layout) {
    const int ne = o.buses - o.internal_buses;
    const int ext_lines = ne - 1 + std::max(1, ne / 3);
    const int int_lines = o.branches - o.tie_lines - ext_lines;
    // 115 kV lines: x grows with length; the external equivalent's network is stiffer.
    for (auto [a, b] : geometric_graph(layout.pos, layout.internal, int_lines))
        add_line(c, a, b, 0.02 + 0.15 * layout.distance(a, b));
    for (auto [a, b] : geometric_graph(layout.pos, layout.external, ext_lines))
        add_line(c, a, b, 0.004 + 0.01 * layout.distance(a, b));
    std::vector<int> east = layout.internal;
    std::sort(east.begin(), east.end(),
              [&](int a, int b) { return layout.pos[row(a)].x > layout.pos[row(b)].x; });
    for (int t = 0; t < o.tie_lines; ++t) {
        const int a = east[row(t)];
        const int b = *std::min_element(
            layout.external.begin(), layout.external.end(),
            [&](int u, int v) { return layout.distance(a, u) < layout.distance(a, v); });
        add_line(c, a, b, 0.03);
    }
}

// Where the machines and the battery sit (bus rows): g1, g2 and the battery near the centre
// of the internal area, ext at the external equivalent's last bus (the REF bus).
struct Sites {
    std::vector<int> by_centre;  ///< internal buses, nearest the centre first
    int g1 = 0, g2 = 0, battery = 0, ext = 0;
};

Sites choose_sites(const Layout& layout) {
    Sites s;
    s.by_centre = layout.internal;
    std::sort(s.by_centre.begin(), s.by_centre.end(), [&](int a, int b) {
        return dist(layout.pos[row(a)], {0.5, 0.5}) < dist(layout.pos[row(b)], {0.5, 0.5});
    });
    s.g1 = s.by_centre[5];
    s.g2 = s.by_centre[0];
    s.battery = s.by_centre[2];
    s.ext = layout.external.back();
    return s;
}

// Loads on 80 % of the internal buses, log-normal sizes scaled to the total; rounding to
// 0.01 MW leaves a remainder, which the last loaded bus takes so the total is exact.
void place_loads(Case& c, const SyntheticCaseOptions& o, core::RandomStream& rng) {
    const int ni = o.internal_buses;
    std::vector<double> w(row(ni), 0.0);
    double wsum = 0.0;
    for (int b = 0; b < ni; ++b) {
        if (rng.uniform() < 0.8) w[row(b)] = rng.lognormal(1.0, 0.6);
        wsum += w[row(b)];
    }
    double assigned = 0.0;
    int last_load = 0;
    for (int b = 0; b < ni; ++b) {
        const double pd = std::round(o.load_mw * w[row(b)] / wsum * 100.0) / 100.0;
        c.buses[row(b)].pd_mw = pd;
        c.buses[row(b)].qd_mvar = std::round(25.0 * pd) / 100.0;
        assigned += pd;
        if (pd > 0.0) last_load = b;
    }
    c.buses[row(last_load)].pd_mw += std::round((o.load_mw - assigned) * 100.0) / 100.0;
}

struct MachineSpec {
    int bus = 0;  ///< bus row
    std::string name, fuel;
    double pg_mw = 0.0, pmin_mw = 0.0, pmax_mw = 0.0, mbase_mva = 0.0;
    double ramp_agc_mw_per_min = 0.0, vg_pu = 1.0;
};

// A machine with a reactive range of -0.4..0.6 of its rating; its bus becomes PV.
void add_machine(Case& c, const MachineSpec& spec) {
    Generator g;
    g.bus = spec.bus + 1;
    g.name = spec.name;
    g.fuel = spec.fuel;
    g.pg_mw = spec.pg_mw;
    g.pmin_mw = spec.pmin_mw;
    g.pmax_mw = spec.pmax_mw;
    g.mbase_mva = spec.mbase_mva;
    g.ramp_agc_mw_per_min = spec.ramp_agc_mw_per_min;
    g.vg_pu = spec.vg_pu;
    g.qmax_mvar = 0.6 * spec.mbase_mva;
    g.qmin_mvar = -0.4 * spec.mbase_mva;
    c.generators.push_back(g);
    if (c.buses[row(spec.bus)].type == BusType::kPq) c.buses[row(spec.bus)].type = BusType::kPv;
}

constexpr double kG1DispatchMw = 100.0, kG2DispatchMw = 150.0;

double renewable_total_mw(const SyntheticCaseOptions& o) {
    return o.renewable_fraction * o.load_mw;
}

// The REF machine's DC output equals the scheduled import (lossless network).
double scheduled_import_mw(const SyntheticCaseOptions& o) {
    return o.load_mw - renewable_total_mw(o) - kG1DispatchMw - kG2DispatchMw;
}

void add_dispatchable_machines(Case& c, const SyntheticCaseOptions& o, const Sites& sites) {
    add_machine(
        c, {sites.ext, "ext", "ng", scheduled_import_mw(o), 0.0, 10000.0, 10000.0, 600.0, 1.02});
    add_machine(c, {sites.g1, "g1", "coal", kG1DispatchMw, 30.0, 150.0, 170.0, 15.0, 1.01});
    add_machine(c, {sites.g2, "g2", "ng", kG2DispatchMw, 50.0, 250.0, 280.0, 20.0, 1.01});
}

// Wind and solar units at random among the buses nearest the centre (not the machines' or
// the battery's), each a fixed output (pmin = pmax) sharing the renewable total in random
// proportions, the last taking the rounding remainder. Returns how many there are.
std::size_t add_renewables(Case& c,
                           const SyntheticCaseOptions& o,
                           const Sites& sites,
                           core::RandomStream& rng) {
    const double ren_total = renewable_total_mw(o);
    std::vector<int> ren_buses;
    for (int b : sites.by_centre)
        if (b != sites.g1 && b != sites.g2 && b != sites.battery &&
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
        add_machine(c, {ren_buses[k], fmt::format("{}_{}", wind ? "wind" : "solar", k + 1),
                        wind ? "wind" : "solar", pg, pg, pg, std::ceil(pg / 0.9), 0.0, 1.0});
    }
    return ren_buses.size();
}

// Polynomial costs ($/h), set so that the case's dispatch is its own DC OPF optimum: every
// dispatchable machine's marginal cost 2 c2 P + c1 equals lambda = 40 $/MWh at its Pg (no
// line binds there), so the OPF schedule P_G^r is the operating point the scenarios start
// from. The external energy has the flattest curve, renewables are free.
void set_costs(Case& c) {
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
}

// Fleet buses (bus numbers, ascending): the ten largest loads away from the battery.
std::vector<int> choose_fleet_buses(const Case& c, int internal_buses, int battery_bus) {
    std::vector<int> loads;
    for (int b = 0; b < internal_buses; ++b)
        if (c.buses[row(b)].pd_mw > 0.0 && b + 1 != battery_bus) loads.push_back(b);
    std::sort(loads.begin(), loads.end(),
              [&](int a, int b) { return c.buses[row(a)].pd_mw > c.buses[row(b)].pd_mw; });
    std::vector<int> fleet;
    for (int k = 0; k < 10 && k < static_cast<int>(loads.size()); ++k)
        fleet.push_back(loads[row(k)] + 1);
    std::sort(fleet.begin(), fleet.end());
    return fleet;
}

int area_of(const Case& c, int bus_number) {
    return c.buses[row(c.bus_index(bus_number))].area;
}

// Per branch, the MW of flow per MW of the battery's transfer: 60 MW into the battery from
// g2 or from the external machine (the REF bus, PTDF column zero), whichever moves it more.
std::vector<double> battery_transfer_sensitivity(const Case& c, int battery_bus, int g2_bus) {
    const Eigen::MatrixXd h = make_ptdf(c);
    const int bb = c.bus_index(battery_bus), b2 = c.bus_index(g2_bus);
    std::vector<double> sens(c.branches.size());
    for (std::size_t l = 0; l < c.branches.size(); ++l) {
        const auto li = static_cast<Eigen::Index>(l);
        sens[l] = std::max(std::abs(h(li, bb) - h(li, b2)), std::abs(h(li, bb)));
    }
    return sens;
}

// Ratings from the base flows and the battery's transfer, ties at least 250 MW and the
// external equivalent's lines at least 2000 MW (it stands for a large network).
void rate_branches(Case& c, const DcPowerFlowResult& flow, const std::vector<double>& sens) {
    for (std::size_t l = 0; l < c.branches.size(); ++l) {
        const int from_area = area_of(c, c.branches[l].f_bus);
        const bool tie = from_area != area_of(c, c.branches[l].t_bus);
        double rate = ceil_to(1.5 * (std::abs(flow.pf_mw[l]) + 60.0 * sens[l]) + 20.0, 10.0);
        if (tie) rate = std::max(rate, 250.0);
        if (from_area == 2 && !tie) rate = std::max(rate, 2000.0);
        c.branches[l].rate_a_mva = c.branches[l].rate_b_mva = c.branches[l].rate_c_mva = rate;
    }
}

// A few heavily loaded lines far from the battery's path get tight ratings (10 % above the
// base flow), so that the MPC's line limits have something to bind. Returns their branch
// rows (1-based).
std::vector<int> tighten_heavy_lines(Case& c,
                                     const DcPowerFlowResult& flow,
                                     const std::vector<double>& sens) {
    std::vector<std::size_t> order(c.branches.size());
    for (std::size_t l = 0; l < order.size(); ++l) order[l] = l;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        return std::abs(flow.pf_mw[a]) > std::abs(flow.pf_mw[b]);
    });
    std::vector<int> tight;
    for (std::size_t l : order) {
        if (tight.size() >= 5) break;
        const Branch& br = c.branches[l];
        if (area_of(c, br.f_bus) != 1 || area_of(c, br.t_bus) != 1) continue;
        if (sens[l] >= 0.02) continue;
        const double rate = ceil_to(1.1 * std::abs(flow.pf_mw[l]), 1.0);
        c.branches[l].rate_a_mva = c.branches[l].rate_b_mva = c.branches[l].rate_c_mva = rate;
        tight.push_back(static_cast<int>(l) + 1);
    }
    return tight;
}

// The checks the experiments rely on (docs/grid.md, "The synthetic 161-bus system"): no line
// binds on the battery's transfer.
void check_battery_transfer(const Case& c,
                            const DcPowerFlowResult& flow,
                            const std::vector<double>& sens) {
    for (std::size_t l = 0; l < c.branches.size(); ++l)
        if (std::abs(flow.pf_mw[l]) + 60.0 * sens[l] > c.branches[l].rate_a_mva)
            throw core::SolverError(fmt::format(
                "case synth: branch row {} would bind on the battery's transfer", l + 1));
}

// Stores the AC solution as the case's voltages, as a solved MATPOWER case does (the REF
// bus's angle exactly zero).
void store_ac_voltages(Case& c, const AcPowerFlowResult& ac, int ref_bus) {
    for (std::size_t b = 0; b < c.buses.size(); ++b) {
        c.buses[b].vm_pu = std::round(ac.vm_pu[b] * 1e6) / 1e6;
        c.buses[b].va_deg = std::round(ac.va_deg[b] * 1e4) / 1e4;
    }
    c.buses[row(ref_bus)].va_deg = 0.0;
}

std::string comma_list(const std::vector<int>& values) {
    std::string list;
    for (int v : values) list += (list.empty() ? "" : ", ") + std::to_string(v);
    return list;
}

// What the case's header says it is (the written file's leading comment).
std::string describe(const SyntheticCaseOptions& o,
                     const SyntheticCase& out,
                     const Sites& sites,
                     std::size_t renewable_units,
                     const std::vector<int>& tight,
                     const AcPowerFlowResult& ac) {
    double vmin = 10.0, vmax = 0.0;
    for (double v : ac.vm_pu) vmin = std::min(vmin, v), vmax = std::max(vmax, v);
    return fmt::format(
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
        o.seed, o.buses, o.internal_buses, o.buses - o.internal_buses, out.grid.branches.size(),
        o.tie_lines, o.load_mw, renewable_total_mw(o), renewable_units, sites.ext + 1, sites.g1 + 1,
        sites.g2 + 1, scheduled_import_mw(o), out.battery_bus, comma_list(out.fleet_buses),
        comma_list(tight), ac.iterations, vmin, vmax);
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

// The random draws come in a fixed order (positions, loads, renewable sites and shares), so
// a seed gives one case.
SyntheticCase make_synthetic_case(const SyntheticCaseOptions& o) {
    core::require_valid(o, "case synth");
    core::RandomStream rng(o.seed, 0, 0, core::RngPurpose::kSyntheticCase);
    const Layout layout = place_buses(o, rng);
    SyntheticCase out;
    Case& c = out.grid;
    c.name = "synth161";
    c.base_mva = 100.0;
    add_buses(c, o);
    add_lines(c, o, layout);
    c.reindex();

    const Sites sites = choose_sites(layout);
    out.battery_bus = sites.battery + 1;
    c.buses[row(sites.ext)].type = BusType::kRef;
    place_loads(c, o, rng);
    add_dispatchable_machines(c, o, sites);
    const std::size_t renewable_units = add_renewables(c, o, sites, rng);
    set_costs(c);
    out.fleet_buses = choose_fleet_buses(c, o.internal_buses, out.battery_bus);

    const DcPowerFlowResult flow = solve_dc_power_flow(c);
    const std::vector<double> sens = battery_transfer_sensitivity(c, out.battery_bus, sites.g2 + 1);
    rate_branches(c, flow, sens);
    const std::vector<int> tight = tighten_heavy_lines(c, flow, sens);
    validate(c);
    check_battery_transfer(c, flow, sens);
    const AcPowerFlowResult ac = solve_ac_power_flow(c);
    if (!ac.converged)
        throw core::SolverError(
            fmt::format("case synth (seed {}): the AC power flow does not converge", o.seed));
    store_ac_voltages(c, ac, sites.ext);
    out.description = describe(o, out, sites, renewable_units, tight, ac);
    return out;
}

}  // namespace packetgrid::grid
