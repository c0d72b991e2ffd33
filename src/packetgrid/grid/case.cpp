// SPDX-License-Identifier: MIT
#include "packetgrid/grid/case.hpp"

#include <fmt/format.h>

#include <cmath>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::grid {

bool Generator::is_renewable() const {
    return fuel == "wind" || fuel == "solar" || fuel == "pv";
}

int Case::bus_index(int number) const {
    const auto it = index_.find(number);
    return it == index_.end() ? -1 : it->second;
}

void Case::reindex() {
    index_.clear();
    for (std::size_t i = 0; i < buses.size(); ++i)
        index_.emplace(buses[i].number, static_cast<int>(i));
}

std::string Case::where(int line) const {
    return line > 0 ? fmt::format("{}:{}", source.string(), line) : source.string();
}

// Physical ranges: far beyond any real system (a continent's load is about 1e6 MW), yet
// small enough that no per-unit value or product of them can overflow in a power flow or a
// dynamic simulation.
constexpr double kMaxPowerMw = 1e7;
constexpr double kMaxImpedancePu = 1e4;
constexpr double kMaxVoltagePu = 10.0;

void validate(const Case& c) {
    auto fail = [&](int line, const std::string& what) {
        throw core::ConfigError(c.where(line) + ": " + what);
    };
    // A table entry within +-limit (infinite limits, MATPOWER's "no limit", when `inf_ok`).
    auto bounded = [&](int line, const char* table, std::size_t row, const char* name, double v,
                       double limit, bool inf_ok = false) {
        if (std::abs(v) <= limit || (inf_ok && std::isinf(v))) return;
        fail(line, fmt::format("{} row {}: {} = {} violates abs({}) <= {:g}", table, row + 1, name,
                               v, name, limit));
    };
    if (!(c.base_mva >= 0.1 && c.base_mva <= 1e6))
        fail(0, fmt::format("baseMVA = {} violates 0.1 <= baseMVA <= 1e6", c.base_mva));
    if (c.buses.empty()) fail(0, "the case has no buses");
    std::unordered_map<int, std::size_t> seen;
    for (std::size_t i = 0; i < c.buses.size(); ++i) {
        const Bus& b = c.buses[i];
        if (auto [it, fresh] = seen.emplace(b.number, i); !fresh)
            fail(b.line, fmt::format("bus row {}: duplicate bus number {} (first at row {})", i + 1,
                                     b.number, it->second + 1));
        const int t = static_cast<int>(b.type);
        if (t < 1 || t > 4) fail(b.line, fmt::format("bus row {}: type {} is not 1-4", i + 1, t));
        for (const auto& [name, v] : {std::pair{"Pd", b.pd_mw}, std::pair{"Qd", b.qd_mvar},
                                      std::pair{"Gs", b.gs_mw}, std::pair{"Bs", b.bs_mvar}})
            bounded(b.line, "bus", i, name, v, kMaxPowerMw);
        bounded(b.line, "bus", i, "Vm", b.vm_pu, kMaxVoltagePu);
        bounded(b.line, "bus", i, "Va", b.va_deg, 1e6);
    }
    for (std::size_t i = 0; i < c.generators.size(); ++i) {
        const Generator& g = c.generators[i];
        if (c.bus_index(g.bus) < 0)
            fail(g.line, fmt::format("gen row {}: bus {} does not exist", i + 1, g.bus));
        if (g.in_service && !(g.mbase_mva > 0.0))
            fail(g.line,
                 fmt::format("gen row {}: mBase = {} violates mBase > 0", i + 1, g.mbase_mva));
        for (const auto& [name, v] : {std::pair{"Pg", g.pg_mw}, std::pair{"Qg", g.qg_mvar},
                                      std::pair{"mBase", g.mbase_mva}})
            bounded(g.line, "gen", i, name, v, kMaxPowerMw);
        for (const auto& [name, v] :
             {std::pair{"Qmax", g.qmax_mvar}, std::pair{"Qmin", g.qmin_mvar},
              std::pair{"Pmax", g.pmax_mw}, std::pair{"Pmin", g.pmin_mw}})
            bounded(g.line, "gen", i, name, v, kMaxPowerMw, true);
        bounded(g.line, "gen", i, "Vg", g.vg_pu, kMaxVoltagePu);
    }
    for (std::size_t i = 0; i < c.branches.size(); ++i) {
        const Branch& br = c.branches[i];
        for (int bus : {br.f_bus, br.t_bus})
            if (c.bus_index(bus) < 0)
                fail(br.line, fmt::format("branch row {} ({}-{}): bus {} does not exist", i + 1,
                                          br.f_bus, br.t_bus, bus));
        if (br.f_bus == br.t_bus)
            fail(br.line, fmt::format("branch row {}: both ends at bus {}", i + 1, br.f_bus));
        for (const auto& [name, v] : {std::pair{"r", br.r_pu}, std::pair{"x", br.x_pu},
                                      std::pair{"b", br.b_pu}, std::pair{"ratio", br.tap}})
            bounded(br.line, "branch", i, name, v, kMaxImpedancePu);
        for (const auto& [name, v] :
             {std::pair{"rateA", br.rate_a_mva}, std::pair{"rateB", br.rate_b_mva},
              std::pair{"rateC", br.rate_c_mva}})
            bounded(br.line, "branch", i, name, v, kMaxPowerMw, true);
        bounded(br.line, "branch", i, "angle", br.shift_deg, 360.0);
    }
    const std::size_t ng = c.generators.size();
    if (!c.gencost.empty() && c.gencost.size() != ng && c.gencost.size() != 2 * ng)
        fail(c.gencost.front().line,
             fmt::format("gencost has {} rows for {} generators (needs {} or {})", c.gencost.size(),
                         ng, ng, 2 * ng));
    for (std::size_t i = 0; i < c.gencost.size(); ++i) {
        const GenCost& gc = c.gencost[i];
        if (gc.model != 1 && gc.model != 2)
            fail(gc.line, fmt::format("gencost row {}: model {} is not 1 or 2", i + 1, gc.model));
        if (gc.model == 1 && (gc.coefficients.size() < 4 || gc.coefficients.size() % 2 != 0))
            fail(gc.line, fmt::format("gencost row {}: a piecewise-linear cost needs at least "
                                      "two (x, y) points",
                                      i + 1));
    }
}

}  // namespace packetgrid::grid
