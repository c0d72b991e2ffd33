// SPDX-License-Identifier: MIT
#include "packetgrid/pem/battery.hpp"

#include <gtest/gtest.h>

namespace packetgrid::pem {
namespace {

TEST(Battery, EfficienciesApplyInTheRightDirection) {
    // One hour at 5 kW: +4.75 kWh stored charging, -5/0.95 kWh discharging.
    EXPECT_NEAR(advance_battery_kwh(5.0, 5.0, 0.95, 0.95, 3600.0), 9.75, 1e-12);
    EXPECT_NEAR(advance_battery_kwh(9.75, -5.0, 0.95, 0.95, 3600.0), 9.75 - 5.0 / 0.95, 1e-12);
}

TEST(BatteryOptions, RefusesABandWithMinAboveMax) {
    BatteryOptions o;
    core::Refusal why;
    EXPECT_TRUE(o.is_valid(&why));
    o.soc_min = 0.8;
    o.soc_max = 0.3;
    EXPECT_FALSE(o.is_valid(&why));
    EXPECT_NE(why.message().find("soc_max"), std::string::npos);
    o = BatteryOptions{};
    o.eta_ch = 1.2;
    EXPECT_FALSE(o.is_valid(&why));
}

}  // namespace
}  // namespace packetgrid::pem
