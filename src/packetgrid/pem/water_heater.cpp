// SPDX-License-Identifier: MIT
#include "packetgrid/pem/water_heater.hpp"

#include <cmath>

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

}  // namespace packetgrid::pem
