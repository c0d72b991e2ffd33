// SPDX-License-Identifier: MIT
#include "packetgrid/pem/water_heater.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace packetgrid::pem {
namespace {

TankParams default_tank() {
    const WaterHeaterOptions o;
    return {gallons_to_heat_capacity_j_per_k(o.tank_gal), btu_per_h_f_to_w_per_k(o.ua_btu_per_h_f),
            o.power_kw * 1e3, fahrenheit_to_celsius(o.inlet_f), fahrenheit_to_celsius(o.ambient_f)};
}

// Independent reference: the ODE C dT/dt = P s + UA (Ta - T) + g (Tin - T) integrated by
// classical RK4 with 0.1 s steps. RK4's global error is O(h^4 / tau^4) ~ 1e-20 relative for
// tau >= 10 min, so agreement to 1e-9 K tests the closed form, not the integrator.
double rk4(const TankParams& p, double t, bool on, double g, double dt_s) {
    auto f = [&](double x) {
        return ((on ? p.power_w : 0.0) + p.ua_w_per_k * (p.ambient_c - x) + g * (p.inlet_c - x)) /
               p.capacity_j_per_k;
    };
    const double h = 0.1;
    for (int i = 0; i < static_cast<int>(std::lround(dt_s / h)); ++i) {
        const double k1 = f(t), k2 = f(t + h / 2 * k1), k3 = f(t + h / 2 * k2), k4 = f(t + h * k3);
        t += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    return t;
}

TEST(WaterHeater, ExactUpdateMatchesTheOde) {
    const TankParams p = default_tank();
    for (bool on : {false, true}) {
        for (double g : {0.0, gpm_to_heat_capacity_flow_w_per_k(2.0)}) {
            const TankStep s = advance_tank(p, 52.0, on, g, 600.0);
            EXPECT_NEAR(s.temp_c, rk4(p, 52.0, on, g, 600.0), 1e-9) << on << " " << g;
        }
    }
}

TEST(WaterHeater, StepsComposeAndMeanTemperatureIsTheIntegral) {
    const TankParams p = default_tank();
    const double g = gpm_to_heat_capacity_flow_w_per_k(1.5);
    double t = 50.0, integral = 0.0;
    for (int i = 0; i < 300; ++i) {
        const TankStep s = advance_tank(p, t, true, g, 2.0);
        integral += s.mean_temp_c * 2.0;
        t = s.temp_c;
    }
    const TankStep once = advance_tank(p, 50.0, true, g, 600.0);
    EXPECT_NEAR(t, once.temp_c, 1e-9);  // semigroup: 300 steps of 2 s = one of 600 s
    EXPECT_NEAR(integral, once.mean_temp_c * 600.0, 1e-6);
}

TEST(WaterHeater, DefaultTankMatchesGridLabDNumbers) {
    // docs/pem.md, "Water heater": C ~ 417 Btu/F (0.220 kWh/K), tau = C/UA ~ 208 h, heating ~ 36.8
    // F/h, a +-10 F band stores ~2.44 kWh. Tolerances: the last digit quoted.
    const TankParams p = default_tank();
    EXPECT_NEAR(p.capacity_j_per_k / 3.6e6, 0.220, 0.0005);
    EXPECT_NEAR(p.capacity_j_per_k / p.ua_w_per_k / 3600.0, 208.0, 0.5);
    const double f_per_h = p.power_w / p.capacity_j_per_k * 3600.0 * 1.8;
    EXPECT_NEAR(f_per_h, 36.8, 0.05);
    EXPECT_NEAR(p.capacity_j_per_k * fahrenheit_delta_to_kelvin(20.0) / 3.6e6, 2.44, 0.005);
}

TEST(WaterHeaterOptions, RefusesBadValues) {
    WaterHeaterOptions o;
    core::Refusal why;
    EXPECT_TRUE(o.is_valid(&why)) << why.message();
    o.count = 0;
    EXPECT_FALSE(o.is_valid(&why));
    o = WaterHeaterOptions{};
    o.setpoint_mean_f = 70;  // band below the inlet and ambient
    EXPECT_FALSE(o.is_valid(&why));
    EXPECT_NE(why.message().find("setpoint_mean_f"), std::string::npos);
}

}  // namespace
}  // namespace packetgrid::pem
