// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <cstdint>
#include <utility>

#include "packetgrid/core/fields.hpp"

namespace packetgrid::pem {

/// What a heat pump group does with its compressor: heat the house (charging raises the air
/// temperature) or cool it (charging lowers it).
enum class HvacMode : std::uint8_t { kHeating, kCooling };
inline constexpr std::pair<HvacMode, const char*> kHvacModeNames[] = {
    {HvacMode::kHeating, "heating"},
    {HvacMode::kCooling, "cooling"},
};

/// A group of packetized heat pumps or air conditioners, each a house in the equivalent
/// thermal parameter (ETP) model of GridLAB-D's `house`: an air node and a mass node
/// (docs/pem.md, "Heat pump"). Defaults are a 2,500 ft^2 single-storey house as GridLAB-D
/// derives it (air capacity 3 x rho c_p x volume, total mass 2 Btu/F per ft^2) with a
/// 3.5 kW, COP 3 heat pump: at 35 F outdoors it runs about half the time.
struct HeatPumpOptions {
    std::int64_t count = 100;
    HvacMode mode = HvacMode::kHeating;
    /// Compressor electric power while on, kW, and its coefficient of performance (heat
    /// moved per unit of electricity, held constant over the outdoor range).
    double power_kw = 3.5;
    double cop = 3.0;
    /// Envelope conductance from indoor air to outdoors, Btu/(h F); each house draws its
    /// own from a normal distribution with relative spread `ua_spread`.
    double ua_btu_per_h_f = 500.0;
    double ua_spread = 0.1;
    /// Heat capacities of the air node (air and furnishings) and of the mass node
    /// (walls, floors, contents), Btu/F; conductance between them, Btu/(h F).
    double air_capacity_btu_per_f = 1060.0;
    double mass_capacity_btu_per_f = 3940.0;
    double mass_conductance_btu_per_h_f = 6000.0;
    /// Internal gains (occupants, appliances), W, split equally between air and mass.
    double internal_gain_w = 500.0;
    /// Thermostat set-point: normal with this mean and standard deviation, deg F.
    double setpoint_mean_f = 70.0;
    double setpoint_sd_f = 1.0;
    /// Comfort band half width around the set-point, deg F: z = 0 at the band edge where
    /// the house needs the compressor, z = 1 at the other.
    double band_half_width_f = 1.8;
    /// Compressor protection: once on it stays on at least min_on_s, once off it stays off
    /// at least min_off_s (GridLAB-D's and most thermostats' lockout). Multiples of the
    /// device step; min_on_s at most the packet length.
    double min_on_s = 120.0;
    double min_off_s = 120.0;
    /// Re-entry hysteresis of a house, as a fraction of its band, in place of the PEM
    /// options' (which the water heaters and batteries keep). The air node crosses the band
    /// in minutes, so a house that re-enters just inside its floor falls out again within
    /// its lockout, and the houses at the floor chatter in step (docs/pem.md, "A mixed
    /// fleet"); 0.3 lets a forced-on house heat a third of the band before it requests.
    double reentry_margin = 0.3;

    template <class V>
    void visit(V& v) {
        v("count", count, {"", "heat pumps in the group"});
        v("mode", mode, {"", "what the compressor does"},
          core::EnumNames<HvacMode>(kHvacModeNames));
        v("power_kw", power_kw, {"kW", "compressor electric power"});
        v("cop", cop, {"", "coefficient of performance"});
        v("ua_btu_per_h_f", ua_btu_per_h_f, {"Btu/(h F)", "envelope conductance, mean"});
        v("ua_spread", ua_spread, {"", "relative standard deviation of UA"});
        v("air_capacity_btu_per_f", air_capacity_btu_per_f, {"Btu/F", "air node heat capacity"});
        v("mass_capacity_btu_per_f", mass_capacity_btu_per_f, {"Btu/F", "mass node heat capacity"});
        v("mass_conductance_btu_per_h_f", mass_conductance_btu_per_h_f,
          {"Btu/(h F)", "air-to-mass conductance"});
        v("internal_gain_w", internal_gain_w, {"W", "internal heat gains"});
        v("setpoint_mean_f", setpoint_mean_f, {"F", "thermostat set-point, mean"});
        v("setpoint_sd_f", setpoint_sd_f, {"F", "thermostat set-point, standard deviation"});
        v("band_half_width_f", band_half_width_f, {"F", "comfort band half width"});
        v("min_on_s", min_on_s, {"s", "compressor minimum on time"});
        v("min_off_s", min_off_s, {"s", "compressor minimum off time"});
        v("reentry_margin", reentry_margin, {"", "re-entry hysteresis, fraction of the band"});
        PG_RULE(v, count, count > 0 && count <= 100000000);
        PG_RULE(v, power_kw, power_kw > 0.0 && power_kw <= 100.0);
        PG_RULE(v, cop, cop >= 0.5 && cop <= 10.0);
        PG_RULE(v, ua_btu_per_h_f, ua_btu_per_h_f >= 10.0 && ua_btu_per_h_f <= 1e5);
        PG_RULE(v, ua_spread, ua_spread >= 0.0 && ua_spread <= 0.3);
        PG_RULE(v, air_capacity_btu_per_f,
                air_capacity_btu_per_f >= 10.0 && air_capacity_btu_per_f <= 1e6);
        PG_RULE(v, mass_capacity_btu_per_f,
                mass_capacity_btu_per_f >= 10.0 && mass_capacity_btu_per_f <= 1e7);
        PG_RULE(v, mass_conductance_btu_per_h_f,
                mass_conductance_btu_per_h_f >= 10.0 && mass_conductance_btu_per_h_f <= 1e6);
        PG_RULE(v, internal_gain_w, internal_gain_w >= 0.0 && internal_gain_w <= 1e5);
        PG_RULE(v, setpoint_mean_f, setpoint_mean_f >= 40.0 && setpoint_mean_f <= 100.0);
        PG_RULE(v, setpoint_sd_f, setpoint_sd_f >= 0.0 && setpoint_sd_f <= 10.0);
        PG_RULE(v, band_half_width_f, band_half_width_f >= 0.5 && band_half_width_f <= 10.0);
        PG_RULE(v, min_on_s, min_on_s >= 0.0 && min_on_s <= 3600.0);
        PG_RULE(v, min_off_s, min_off_s >= 0.0 && min_off_s <= 3600.0);
        PG_RULE(v, reentry_margin, reentry_margin >= 0.0 && reentry_margin < 0.5);
    }
    bool is_valid(core::Refusal* why = nullptr) const { return core::check_rules(*this, why); }
};

/// One house's ETP constants in SI.
struct EtpParams {
    double air_capacity_j_per_k = 0.0;      ///< C_a
    double mass_capacity_j_per_k = 0.0;     ///< C_m
    double ua_w_per_k = 0.0;                ///< envelope conductance U_A
    double mass_conductance_w_per_k = 0.0;  ///< H_m
};

/// The exact discrete-time ETP model over a step of dt_s with constant inputs (docs/pem.md,
/// "Heat pump"): for x = (T_a, T_m), x' = A x + b,
///   C_a T_a' = U_A (T_o - T_a) + H_m (T_m - T_a) + Q_a,
///   C_m T_m' = H_m (T_a - T_m) + Q_m,
/// so x(dt) = x_inf + Phi (x0 - x_inf) with Phi = exp(A dt), and the step's integral of x is
/// x_inf dt + Psi (x0 - x_inf) with Psi = A^-1 (Phi - I). Both matrices depend on the house
/// and the step only, so each house keeps them.
struct EtpPropagator {
    std::array<double, 4> phi{};  ///< row-major exp(A dt)
    std::array<double, 4> psi{};  ///< row-major A^-1 (exp(A dt) - I), seconds

    EtpPropagator() = default;
    EtpPropagator(const EtpParams& p, double dt_s);
};

/// Temperatures of a house after one step, and the step's mean air temperature (for the
/// heat lost through the envelope).
struct EtpStep {
    double air_c = 0.0, mass_c = 0.0, mean_air_c = 0.0;
};

/// Steady state of the ETP model with heat q_air_w into the air and q_mass_w into the mass
/// at outdoor temperature outdoor_c: T_a = T_o + (Q_a + Q_m)/U_A, T_m = T_a + Q_m/H_m.
std::pair<double, double> etp_steady_state(const EtpParams& p,
                                           double outdoor_c,
                                           double q_air_w,
                                           double q_mass_w);

/// One exact step of the ETP model (the inputs held over the step).
EtpStep advance_etp(const EtpParams& p,
                    const EtpPropagator& prop,
                    double air_c,
                    double mass_c,
                    double outdoor_c,
                    double q_air_w,
                    double q_mass_w,
                    double dt_s);

/// Btu/F to J/K and Btu/(h F) to W/K.
double btu_per_f_to_j_per_k(double c);

}  // namespace packetgrid::pem
