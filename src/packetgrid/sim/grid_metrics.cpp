// SPDX-License-Identifier: MIT
#include "packetgrid/sim/grid_metrics.hpp"

#include <algorithm>
#include <cmath>

namespace packetgrid::sim {

GridMetrics::GridMetrics(const grid::GridModel& g) : f0_hz_(g.options().frequency_hz) {
    const std::size_t na = g.area_numbers().size();
    last_ace_.assign(na, 0.0);
    ace_sq_.assign(na, 0.0);
    ace_max_.assign(na, 0.0);
    const auto& c = g.grid_case();
    for (int m = 0; m < g.machines(); ++m) {
        double c2 = 1.0;
        for (std::size_t row = 0; row < c.generators.size() && row < c.gencost.size(); ++row) {
            const auto& k = c.gencost[row];
            if (c.generators[row].name == g.machine_name(m) && k.model == 2 &&
                k.coefficients.size() >= 3)
                c2 = k.coefficients[k.coefficients.size() - 3];
        }
        cost_coefficient_.push_back(c2);
    }
    gen_max_dev_.assign(static_cast<std::size_t>(g.machines()), 0.0);
    gen_cost_.assign(static_cast<std::size_t>(g.machines()), 0.0);
}

void GridMetrics::add(const grid::GridModel& g,
                      double dt_s,
                      const std::function<double(int)>& ace_mw) {
    const double f = g.f_coi_hz();
    nadir_hz_ = std::min(nadir_hz_, f);
    zenith_hz_ = std::max(zenith_hz_, f);
    max_abs_dev_hz_ = std::max(max_abs_dev_hz_, std::abs(f - f0_hz_));
    sq_dev_ += (f - f0_hz_) * (f - f0_hz_) * dt_s;
    time_s_ += dt_s;
    if (const auto v = g.voltage_range_pu()) {
        vm_min_pu_ = std::min(vm_min_pu_, v->first);
        vm_max_pu_ = std::max(vm_max_pu_, v->second);
    }
    for (std::size_t a = 0; a < last_ace_.size(); ++a) {
        const double ace = ace_mw(static_cast<int>(a));
        last_ace_[a] = ace;
        ace_sq_[a] += ace * ace * dt_s;
        ace_max_[a] = std::max(ace_max_[a], std::abs(ace));
    }
    for (int m = 0; m < g.machines(); ++m) {
        const auto u = static_cast<std::size_t>(m);
        const double dev = g.machine_pe_mw(m) - g.machine_p_initial_mw(m);
        gen_max_dev_[u] = std::max(gen_max_dev_[u], std::abs(dev));
        gen_cost_[u] += cost_coefficient_[u] * dev * dev * dt_s / 3600.0;
    }
}

void GridMetrics::to_json(const grid::GridModel& g,
                          const std::function<std::string(int)>& area_name,
                          nlohmann::ordered_json& s) const {
    const double t = std::max(time_s_, 1e-12);
    s["frequency"] = {{"nadir_hz", nadir_hz_},
                      {"zenith_hz", zenith_hz_},
                      {"max_abs_dev_hz", max_abs_dev_hz_},
                      {"rms_dev_hz", std::sqrt(sq_dev_ / t)}};
    if (g.voltage_range_pu()) s["voltage"] = {{"vm_min_pu", vm_min_pu_}, {"vm_max_pu", vm_max_pu_}};
    for (std::size_t a = 0; a < last_ace_.size(); ++a)
        s["ace"][area_name(g.area_numbers()[a])] = {{"rms_mw", std::sqrt(ace_sq_[a] / t)},
                                                    {"max_abs_mw", ace_max_[a]}};
    for (int m = 0; m < g.machines(); ++m) {
        const auto u = static_cast<std::size_t>(m);
        s["generators"][g.machine_name(m)] = {{"max_abs_dev_mw", gen_max_dev_[u]},
                                              {"deviation_cost", gen_cost_[u]},
                                              {"cost_coefficient", cost_coefficient_[u]},
                                              {"p_initial_mw", g.machine_p_initial_mw(m)},
                                              {"p_final_mw", g.machine_pe_mw(m)}};
    }
}

}  // namespace packetgrid::sim
