// SPDX-License-Identifier: MIT
#pragma once

#include <cstdint>
#include <string>

#include "packetgrid/core/fields.hpp"

namespace packetgrid::pem {

/// A group of behind-the-meter batteries under PEM. Defaults (5 kW / 13.5 kWh, 0.95 each
/// way, band [0.1, 0.9]) are ours: the literature read gives none (docs/pem.md, "Battery").
struct BatteryOptions {
    std::int64_t count = 100;
    /// Charge and discharge power at the grid terminal, kW.
    double power_kw = 5.0;
    /// Usable energy capacity, kWh.
    double capacity_kwh = 13.5;
    /// Charge efficiency (grid to cells) and discharge efficiency (cells to grid), in (0, 1].
    double eta_ch = 0.95;
    double eta_dis = 0.95;
    /// QoS band as a fraction of capacity; z = (soc - soc_min)/(soc_max - soc_min).
    double soc_min = 0.1;
    double soc_max = 0.9;
    /// Set-point inside the band where the charge and discharge hazards are both 1/M.
    double soc_set = 0.5;

    template <class V>
    void visit(V& v) {
        v("count", count, {"", "batteries in the group"});
        v("power_kw", power_kw, {"kW", "packet power at the terminal"});
        v("capacity_kwh", capacity_kwh, {"kWh", "usable energy capacity"});
        v("eta_ch", eta_ch, {"", "charge efficiency"});
        v("eta_dis", eta_dis, {"", "discharge efficiency"});
        v("soc_min", soc_min, {"", "QoS band floor, fraction of capacity"});
        v("soc_max", soc_max, {"", "QoS band ceiling, fraction of capacity"});
        v("soc_set", soc_set, {"", "set-point inside the band"});
        PG_RULE(v, count, count > 0 && count <= 100000000);
        PG_RULE(v, power_kw, power_kw > 0.0 && power_kw <= 1000.0);
        PG_RULE(v, capacity_kwh, capacity_kwh > 0.0 && capacity_kwh <= 10000.0);
        PG_RULE(v, eta_ch, eta_ch > 0.0 && eta_ch <= 1.0);
        PG_RULE(v, eta_dis, eta_dis > 0.0 && eta_dis <= 1.0);
        PG_RULE(v, soc_min, soc_min >= 0.0 && soc_min < 1.0);
        PG_RULE(v, soc_max, soc_max > soc_min && soc_max <= 1.0);
        PG_RULE(v, soc_set, soc_set > soc_min && soc_set < soc_max);
    }
    bool is_valid(core::Refusal* why = nullptr) const { return core::check_rules(*this, why); }
};

/// Cell energy after dt_s at signed terminal power p_kw (consumption-positive):
/// E' = E + dt (eta_ch P_ch - P_dis/eta_dis) (docs/pem.md, "Battery").
inline double advance_battery_kwh(
    double e_kwh, double p_kw, double eta_ch, double eta_dis, double dt_s) {
    const double dt_h = dt_s / 3600.0;
    return p_kw >= 0.0 ? e_kwh + dt_h * eta_ch * p_kw : e_kwh + dt_h * p_kw / eta_dis;
}

}  // namespace packetgrid::pem
