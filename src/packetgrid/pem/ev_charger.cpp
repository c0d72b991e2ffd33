// SPDX-License-Identifier: MIT
#include "packetgrid/pem/ev_charger.hpp"

#include <algorithm>

namespace packetgrid::pem {

EvSession ev_session(const EvChargerOptions& g,
                     std::int64_t day,
                     double clock_start_hour,
                     double arrival_normal,
                     double dwell_normal,
                     double energy_uniform) {
    const double arrival_h =
        g.arrival_mean_h + g.arrival_sd_h * std::clamp(arrival_normal, -3.0, 3.0);
    const double dwell_h =
        std::clamp(g.dwell_mean_h + g.dwell_sd_h * std::clamp(dwell_normal, -3.0, 3.0), 1.0, 23.0);
    EvSession s;
    s.arrival_s = (static_cast<double>(day) * 24.0 + arrival_h - clock_start_hour) * 3600.0;
    s.departure_s = s.arrival_s + dwell_h * 3600.0;
    const double need_kwh =
        g.energy_min_kwh + (g.energy_max_kwh - g.energy_min_kwh) * energy_uniform;
    const double deliverable_kwh = 0.9 * g.efficiency * g.power_kw * dwell_h;
    s.energy_j = std::min(need_kwh, deliverable_kwh) * 3.6e6;
    return s;
}

}  // namespace packetgrid::pem
