// SPDX-License-Identifier: MIT
#pragma once

#include <cstdint>

#include "packetgrid/core/fields.hpp"

namespace packetgrid::pem {

/// A group of packetized EV chargers, one car each, one charging session a day (docs/pem.md,
/// "EV charger"). A session's arrival hour and dwell time are normal, its energy uniform;
/// the defaults are overnight home charging (arrive about 18:30, stay about 12 h, 6-20 kWh).
/// Quality of service is "charged by departure": a session whose remaining time no longer
/// allows idling opts out and charges to the end.
struct EvChargerOptions {
    std::int64_t count = 100;
    /// Charging power at the terminal, kW, and grid-to-battery efficiency.
    double power_kw = 7.2;
    double efficiency = 0.92;
    /// Arrival time of day, hours: mean and standard deviation (clipped at 3 sd).
    double arrival_mean_h = 18.5;
    double arrival_sd_h = 1.5;
    /// Time plugged in, hours: mean and standard deviation (clipped at 3 sd and to [1, 23]).
    double dwell_mean_h = 12.0;
    double dwell_sd_h = 1.5;
    /// Energy the car needs per session, kWh at the battery, uniform in [min, max]. A
    /// session needing more than 90 % of what full power over its dwell delivers is cut to
    /// that (a driver cannot ask for more than the charger gives).
    double energy_min_kwh = 6.0;
    double energy_max_kwh = 20.0;

    template <class V>
    void visit(V& v) {
        v("count", count, {"", "chargers in the group"});
        v("power_kw", power_kw, {"kW", "charging power"});
        v("efficiency", efficiency, {"", "grid-to-battery efficiency"});
        v("arrival_mean_h", arrival_mean_h, {"h", "arrival time of day, mean"});
        v("arrival_sd_h", arrival_sd_h, {"h", "arrival time, standard deviation"});
        v("dwell_mean_h", dwell_mean_h, {"h", "time plugged in, mean"});
        v("dwell_sd_h", dwell_sd_h, {"h", "time plugged in, standard deviation"});
        v("energy_min_kwh", energy_min_kwh, {"kWh", "energy per session, lowest"});
        v("energy_max_kwh", energy_max_kwh, {"kWh", "energy per session, highest"});
        PG_RULE(v, count, count > 0 && count <= 100000000);
        PG_RULE(v, power_kw, power_kw > 0.0 && power_kw <= 1000.0);
        PG_RULE(v, efficiency, efficiency > 0.0 && efficiency <= 1.0);
        PG_RULE(v, arrival_mean_h, arrival_mean_h >= 0.0 && arrival_mean_h < 24.0);
        PG_RULE(v, arrival_sd_h, arrival_sd_h >= 0.0 && arrival_sd_h <= 6.0);
        PG_RULE(v, dwell_mean_h, dwell_mean_h >= 1.0 && dwell_mean_h <= 23.0);
        PG_RULE(v, dwell_sd_h, dwell_sd_h >= 0.0 && dwell_sd_h <= 6.0);
        PG_RULE(v, energy_min_kwh, energy_min_kwh > 0.0);
        PG_RULE(v, energy_max_kwh, energy_max_kwh >= energy_min_kwh && energy_max_kwh <= 500.0);
    }
    bool is_valid(core::Refusal* why = nullptr) const { return core::check_rules(*this, why); }
};

/// One charging session, in seconds of the fleet's clock and J at the battery.
struct EvSession {
    double arrival_s = 0.0, departure_s = 0.0;
    double energy_j = 0.0;
};

/// The session of `day` (0: the day the fleet's clock starts in; `clock_start_hour` is the
/// time of day at clock 0), drawn from the group's distributions with `uniform01` and
/// `normal01` draws (three of them, in this order: arrival, dwell, energy).
EvSession ev_session(const EvChargerOptions& g,
                     std::int64_t day,
                     double clock_start_hour,
                     double arrival_normal,
                     double dwell_normal,
                     double energy_uniform);

/// Laxity of a plugged session, seconds: the time it may still idle and finish by departure
/// at full power, T_rem - E_rem / (eta P). Negative: it cannot finish.
inline double ev_laxity_s(double remaining_j, double time_left_s, double charge_w) {
    return time_left_s - remaining_j / charge_w;
}

}  // namespace packetgrid::pem
