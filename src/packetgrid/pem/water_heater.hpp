// SPDX-License-Identifier: MIT
#pragma once

#include <cstdint>
#include <string>

#include "packetgrid/core/fields.hpp"

namespace packetgrid::pem {

/// A group of electric water heaters with one-node (fully mixed) tanks, in the units their
/// field uses (kW, gallons, deg F, Btu). Defaults follow GridLAB-D's residential water heater
/// (docs/pem.md, "Water heater"); the draw model is ours (docs/pem.md, "Hot-water draws").
struct WaterHeaterOptions {
    /// Number of heaters in the group (> 0).
    std::int64_t count = 1000;
    /// Element power, kW.
    double power_kw = 4.5;
    /// Tank volume, US gallons.
    double tank_gal = 50.0;
    /// Standby heat-loss coefficient, Btu/(h degF); each heater draws its own from a normal
    /// distribution with relative spread `ua_spread`.
    double ua_btu_per_h_f = 2.0;
    double ua_spread = 0.1;
    /// Cold-water inlet and ambient temperatures, deg F.
    double inlet_f = 60.0;
    double ambient_f = 68.0;
    /// Set-point: normal with this mean and standard deviation, deg F.
    double setpoint_mean_f = 125.0;
    double setpoint_sd_f = 3.0;
    /// QoS band half width around the set-point, deg F: z = 0 at set-point - width,
    /// z = 1 at set-point + width (the Packetized Energy field convention).
    double band_half_width_f = 10.0;
    /// Hot-water use per household per day, US gallons, uniform in [min, max]. Draw events
    /// arrive as a Poisson process shaped by the daily profile; each has a flow uniform in
    /// [flow_min, flow_max] gpm and a log-normal duration (median, log-sd).
    double draw_gal_per_day_min = 40.0;
    double draw_gal_per_day_max = 60.0;
    double draw_flow_gpm_min = 1.0;
    double draw_flow_gpm_max = 2.5;
    double draw_duration_median_min = 1.5;
    double draw_duration_sigma = 0.8;

    template <class V>
    void visit(V& v) {
        v("count", count, {"", "heaters in the group"});
        v("power_kw", power_kw, {"kW", "element power"});
        v("tank_gal", tank_gal, {"gal", "tank volume"});
        v("ua_btu_per_h_f", ua_btu_per_h_f, {"Btu/(h F)", "standby loss coefficient, mean"});
        v("ua_spread", ua_spread, {"", "relative standard deviation of UA"});
        v("inlet_f", inlet_f, {"F", "cold-water inlet temperature"});
        v("ambient_f", ambient_f, {"F", "ambient temperature"});
        v("setpoint_mean_f", setpoint_mean_f, {"F", "set-point, mean"});
        v("setpoint_sd_f", setpoint_sd_f, {"F", "set-point, standard deviation"});
        v("band_half_width_f", band_half_width_f, {"F", "QoS band half width"});
        v("draw_gal_per_day_min", draw_gal_per_day_min, {"gal/day", "hot-water use, lowest"});
        v("draw_gal_per_day_max", draw_gal_per_day_max, {"gal/day", "hot-water use, highest"});
        v("draw_flow_gpm_min", draw_flow_gpm_min, {"gpm", "draw flow, lowest"});
        v("draw_flow_gpm_max", draw_flow_gpm_max, {"gpm", "draw flow, highest"});
        v("draw_duration_median_min", draw_duration_median_min, {"min", "draw duration, median"});
        v("draw_duration_sigma", draw_duration_sigma, {"", "draw duration, log-sd"});
        PG_RULE(v, count, count > 0 && count <= 100000000);
        PG_RULE(v, power_kw, power_kw > 0.0 && power_kw <= 100.0);
        PG_RULE(v, tank_gal, tank_gal >= 5.0 && tank_gal <= 1000.0);
        PG_RULE(v, ua_btu_per_h_f, ua_btu_per_h_f > 0.0 && ua_btu_per_h_f <= 100.0);
        PG_RULE(v, ua_spread, ua_spread >= 0.0 && ua_spread <= 0.3);
        PG_RULE(v, inlet_f, inlet_f > 32.0 && inlet_f < 120.0);
        PG_RULE(v, ambient_f, ambient_f > 0.0 && ambient_f < 120.0);
        PG_RULE(v, setpoint_sd_f, setpoint_sd_f >= 0.0 && setpoint_sd_f <= 20.0);
        PG_RULE(v, band_half_width_f, band_half_width_f > 0.5 && band_half_width_f <= 40.0);
        // The whole band, three standard deviations of set-point out, must sit above the
        // inlet and ambient temperatures and below boiling, or the tank cannot reach or
        // hold it.
        const double lo = setpoint_mean_f - 3.0 * setpoint_sd_f - band_half_width_f;
        const double hi = setpoint_mean_f + 3.0 * setpoint_sd_f + band_half_width_f;
        v.rule("setpoint_mean_f", setpoint_mean_f,
               lo > inlet_f + 5.0 && lo > ambient_f + 5.0 && hi < 200.0,
               "the band, 3 sd of set-point out, 5 F above inlet and ambient and below 200 F");
        PG_RULE(v, draw_gal_per_day_min, draw_gal_per_day_min >= 0.0);
        PG_RULE(v, draw_gal_per_day_max,
                draw_gal_per_day_max >= draw_gal_per_day_min && draw_gal_per_day_max <= 1000.0);
        PG_RULE(v, draw_flow_gpm_min, draw_flow_gpm_min > 0.0);
        PG_RULE(v, draw_flow_gpm_max,
                draw_flow_gpm_max >= draw_flow_gpm_min && draw_flow_gpm_max <= 20.0);
        PG_RULE(v, draw_duration_median_min,
                draw_duration_median_min > 0.0 && draw_duration_median_min <= 60.0);
        PG_RULE(v, draw_duration_sigma, draw_duration_sigma >= 0.0 && draw_duration_sigma <= 2.0);
    }
    bool is_valid(core::Refusal* why = nullptr) const { return core::check_rules(*this, why); }
};

/// One tank's physical constants in SI, derived from the options.
struct TankParams {
    double capacity_j_per_k = 0.0;  ///< C = rho V c_p
    double ua_w_per_k = 0.0;        ///< standby loss coefficient
    double power_w = 0.0;           ///< element power
    double inlet_c = 0.0;
    double ambient_c = 0.0;
};

/// Result of advancing a tank over one step with constant inputs.
struct TankStep {
    double temp_c = 0.0;       ///< temperature at the end of the step
    double mean_temp_c = 0.0;  ///< time average of the temperature over the step
};

/// Exact solution of C dT/dt = P s + UA (T_amb - T) + mdot c_p (T_in - T) over dt_s with the
/// element state s and the draw's heat-capacity flow `draw_w_per_k` = mdot c_p held constant
/// (docs/pem.md, "Water heater"): T(t+dt) = T_inf - (T_inf - T) exp(-dt/tau), tau = C/(UA + mdot
/// c_p).
TankStep advance_tank(
    const TankParams& p, double temp_c, bool element_on, double draw_w_per_k, double dt_s);

/// Unit conversions used by the water-heater model (GridLAB-D's constants, residential.h).
double gallons_to_heat_capacity_j_per_k(double gal);
double btu_per_h_f_to_w_per_k(double ua);
double gpm_to_heat_capacity_flow_w_per_k(double gpm);
double fahrenheit_to_celsius(double f);
double fahrenheit_delta_to_kelvin(double df);
double celsius_to_fahrenheit(double c);

}  // namespace packetgrid::pem
