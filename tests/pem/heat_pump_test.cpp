// SPDX-License-Identifier: MIT
#include "packetgrid/pem/heat_pump.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "packetgrid/pem/water_heater.hpp"

namespace packetgrid::pem {
namespace {

EtpParams default_house() {
    const HeatPumpOptions g;
    return {btu_per_f_to_j_per_k(g.air_capacity_btu_per_f),
            btu_per_f_to_j_per_k(g.mass_capacity_btu_per_f),
            btu_per_h_f_to_w_per_k(g.ua_btu_per_h_f),
            btu_per_h_f_to_w_per_k(g.mass_conductance_btu_per_h_f)};
}

// The ETP right-hand side, integrated by classical RK4 as an independent reference.
std::array<double, 2> rk4(const EtpParams& p,
                          std::array<double, 2> x,
                          double outdoor_c,
                          double q_air_w,
                          double q_mass_w,
                          double t_s,
                          double h_s,
                          double* air_integral) {
    auto f = [&](const std::array<double, 2>& y) {
        return std::array<double, 2>{
            (p.ua_w_per_k * (outdoor_c - y[0]) + p.mass_conductance_w_per_k * (y[1] - y[0]) +
             q_air_w) /
                p.air_capacity_j_per_k,
            (p.mass_conductance_w_per_k * (y[0] - y[1]) + q_mass_w) / p.mass_capacity_j_per_k};
    };
    *air_integral = 0.0;
    const int n = static_cast<int>(std::lround(t_s / h_s));
    for (int i = 0; i < n; ++i) {
        const auto k1 = f(x);
        const auto k2 = f({x[0] + 0.5 * h_s * k1[0], x[1] + 0.5 * h_s * k1[1]});
        const auto k3 = f({x[0] + 0.5 * h_s * k2[0], x[1] + 0.5 * h_s * k2[1]});
        const auto k4 = f({x[0] + h_s * k3[0], x[1] + h_s * k3[1]});
        const std::array<double, 2> next{
            x[0] + h_s / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
            x[1] + h_s / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])};
        // Simpson's rule on the air temperature with RK4's own midpoint estimate.
        const double mid = x[0] + 0.5 * h_s * (k1[0] + k2[0]) * 0.5;
        *air_integral += h_s / 6.0 * (x[0] + 4.0 * mid + next[0]);
        x = next;
    }
    return x;
}

// The exact step against RK4 at h = 0.01 s over one device step of 2 s and over an hour of
// steps. The fast eigenvalue is about -2e-3 /s, so h |lambda| = 2e-5 and RK4's error,
// O((h lambda)^4) per unit of time scaled by the temperature gap (~30 K), is below 1e-15 K:
// what is left is rounding, ~1e-13 K per step over 1,800 steps (1e-10 K), bounded by 1e-9.
TEST(EtpModel, ExactStepMatchesFineRungeKutta) {
    const EtpParams p = default_house();
    const double dt = 2.0, outdoor = 1.5, q_air = 10500.0 + 250.0, q_mass = 250.0;
    const EtpPropagator prop(p, dt);
    double air = 20.0, mass = 18.0;
    double integral = 0.0;
    const auto ref = rk4(p, {air, mass}, outdoor, q_air, q_mass, dt, 0.01, &integral);
    const EtpStep s = advance_etp(p, prop, air, mass, outdoor, q_air, q_mass, dt);
    EXPECT_NEAR(s.air_c, ref[0], 1e-9);
    EXPECT_NEAR(s.mass_c, ref[1], 1e-9);
    // Simpson's error with the RK4 midpoint is O(h^3 x'') per step: ~1e-12 K over the step.
    EXPECT_NEAR(s.mean_air_c, integral / dt, 1e-9);

    for (int k = 0; k < 1800; ++k) {
        const EtpStep r = advance_etp(p, prop, air, mass, outdoor, q_air, q_mass, dt);
        air = r.air_c;
        mass = r.mass_c;
    }
    const auto hour = rk4(p, {20.0, 18.0}, outdoor, q_air, q_mass, 3600.0, 0.01, &integral);
    EXPECT_NEAR(air, hour[0], 1e-9);
    EXPECT_NEAR(mass, hour[1], 1e-9);
}

// Held long enough (many slow time constants, C_m/U_A ~ 8 h here), the house settles where
// the heat balance of each node closes: T_a = T_o + (Q_a + Q_m)/U_A, T_m = T_a + Q_m/H_m.
TEST(EtpModel, SettlesAtTheClosedFormSteadyState) {
    const EtpParams p = default_house();
    const double dt = 60.0, outdoor = -5.0, q_air = 4000.0, q_mass = 800.0;
    const EtpPropagator prop(p, dt);
    double air = 20.0, mass = 20.0;
    for (int k = 0; k < 24 * 60 * 20; ++k) {
        const EtpStep r = advance_etp(p, prop, air, mass, outdoor, q_air, q_mass, dt);
        air = r.air_c;
        mass = r.mass_c;
    }
    const auto [air_inf, mass_inf] = etp_steady_state(p, outdoor, q_air, q_mass);
    EXPECT_NEAR(air_inf, outdoor + (q_air + q_mass) / p.ua_w_per_k, 1e-12);
    // 20 days is ~60 slow time constants: the gap is e^-60 of the start's, i.e. rounding.
    EXPECT_NEAR(air, air_inf, 1e-9);
    EXPECT_NEAR(mass, mass_inf, 1e-9);
}

// Heat conservation over one step: what the nodes gain equals the heat in less the
// envelope's loss at the step's mean air temperature. The terms (~2e4 J) come from
// temperature changes of ~1e-2 K taken between values of ~20 K, so each carries a relative
// rounding of ~1e-13; 1e-9 relative leaves room and catches any error in Psi.
TEST(EtpModel, StepConservesHeat) {
    const EtpParams p = default_house();
    const double dt = 2.0, outdoor = 0.0, q_air = 10000.0, q_mass = 300.0;
    const EtpPropagator prop(p, dt);
    const double air = 21.0, mass = 19.0;
    const EtpStep s = advance_etp(p, prop, air, mass, outdoor, q_air, q_mass, dt);
    const double stored =
        p.air_capacity_j_per_k * (s.air_c - air) + p.mass_capacity_j_per_k * (s.mass_c - mass);
    const double flows = (q_air + q_mass - p.ua_w_per_k * (s.mean_air_c - outdoor)) * dt;
    EXPECT_NEAR(stored, flows, 1e-9 * std::abs(flows));
}

}  // namespace
}  // namespace packetgrid::pem
