// SPDX-License-Identifier: MIT
#include "packetgrid/pem/water_heater.hpp"

#include <cmath>

#include "packetgrid/core/options.hpp"

namespace packetgrid::pem {

namespace {
// GridLAB-D residential.h: water density, specific heat, gallons per cubic foot, Btu in J.
constexpr double kRhoLbPerFt3 = 62.4;
constexpr double kCpBtuPerLbF = 0.9994;
constexpr double kGalPerFt3 = 7.4805;
constexpr double kJPerBtu = 1055.05585;
constexpr double kFPerK = 1.8;
}  // namespace

double gallons_to_heat_capacity_j_per_k(double gal) {
    return gal / kGalPerFt3 * kRhoLbPerFt3 * kCpBtuPerLbF * kJPerBtu * kFPerK;
}
double btu_per_h_f_to_w_per_k(double ua) {
    return ua * kJPerBtu / 3600.0 * kFPerK;
}
double gpm_to_heat_capacity_flow_w_per_k(double gpm) {
    return gallons_to_heat_capacity_j_per_k(gpm) / 60.0;
}
double fahrenheit_to_celsius(double f) {
    return (f - 32.0) / kFPerK;
}
double fahrenheit_delta_to_kelvin(double df) {
    return df / kFPerK;
}
double celsius_to_fahrenheit(double c) {
    return c * kFPerK + 32.0;
}

TankStep advance_tank(
    const TankParams& p, double temp_c, bool element_on, double draw_w_per_k, double dt_s) {
    const double g = p.ua_w_per_k + draw_w_per_k;  // total conductance to sinks, W/K
    const double source_w =
        (element_on ? p.power_w : 0.0) + p.ua_w_per_k * p.ambient_c + draw_w_per_k * p.inlet_c;
    const double t_inf = source_w / g;
    const double decay = std::exp(-dt_s * g / p.capacity_j_per_k);
    TankStep out;
    out.temp_c = t_inf - (t_inf - temp_c) * decay;
    // Integral of T over the step: T_inf dt + (T0 - T_inf) tau (1 - exp(-dt/tau)).
    out.mean_temp_c = t_inf + (temp_c - t_inf) * (p.capacity_j_per_k / g) * (1.0 - decay) / dt_s;
    return out;
}

bool WaterHeaterOptions::is_valid(std::string* why) const {
    PG_CHECK_OPTION(why, count, count > 0 && count <= 100000000);
    PG_CHECK_OPTION(why, power_kw, power_kw > 0.0 && power_kw <= 100.0);
    PG_CHECK_OPTION(why, tank_gal, tank_gal >= 5.0 && tank_gal <= 1000.0);
    PG_CHECK_OPTION(why, ua_btu_per_h_f, ua_btu_per_h_f > 0.0 && ua_btu_per_h_f <= 100.0);
    PG_CHECK_OPTION(why, ua_spread, ua_spread >= 0.0 && ua_spread <= 0.3);
    PG_CHECK_OPTION(why, inlet_f, inlet_f > 32.0 && inlet_f < 120.0);
    PG_CHECK_OPTION(why, ambient_f, ambient_f > 0.0 && ambient_f < 120.0);
    PG_CHECK_OPTION(why, setpoint_sd_f, setpoint_sd_f >= 0.0 && setpoint_sd_f <= 20.0);
    PG_CHECK_OPTION(why, band_half_width_f, band_half_width_f > 0.5 && band_half_width_f <= 40.0);
    // The whole band, three standard deviations of set-point out, must sit above the inlet
    // and ambient temperatures and below boiling, or the tank cannot reach or hold it.
    const double lo = setpoint_mean_f - 3.0 * setpoint_sd_f - band_half_width_f;
    const double hi = setpoint_mean_f + 3.0 * setpoint_sd_f + band_half_width_f;
    PG_CHECK_OPTION(why, setpoint_mean_f,
                    setpoint_mean_f - 3.0 * setpoint_sd_f - band_half_width_f > inlet_f + 5.0 &&
                        lo > ambient_f + 5.0 && hi < 200.0);
    PG_CHECK_OPTION(why, draw_gal_per_day_min, draw_gal_per_day_min >= 0.0);
    PG_CHECK_OPTION(why, draw_gal_per_day_max,
                    draw_gal_per_day_max >= draw_gal_per_day_min && draw_gal_per_day_max <= 1000.0);
    PG_CHECK_OPTION(why, draw_flow_gpm_min, draw_flow_gpm_min > 0.0);
    PG_CHECK_OPTION(why, draw_flow_gpm_max,
                    draw_flow_gpm_max >= draw_flow_gpm_min && draw_flow_gpm_max <= 20.0);
    PG_CHECK_OPTION(why, draw_duration_median_min,
                    draw_duration_median_min > 0.0 && draw_duration_median_min <= 60.0);
    PG_CHECK_OPTION(why, draw_duration_sigma,
                    draw_duration_sigma >= 0.0 && draw_duration_sigma <= 2.0);
    return true;
}

}  // namespace packetgrid::pem
