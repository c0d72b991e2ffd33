// SPDX-License-Identifier: MIT
// The grid-scale battery as a VPP: ramp-limited tracking, SoC with efficiencies (the
// paper's S[l+1] = S[l] + T_s (eta_ch P_ch - P_dis / eta_dis)) and hard saturation.
#include "packetgrid/pem/grid_battery.hpp"

#include <gtest/gtest.h>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::pem {
namespace {

GridBatteryOptions battery() {
    GridBatteryOptions o;
    o.power_mw = 50.0;
    o.capacity_mwh = 10.0;
    o.soc_initial = 0.5;
    o.eta_ch = 0.9;
    o.eta_dis = 0.8;
    o.ramp_mw_per_s = 5.0;
    o.step_s = 1.0;
    return o;
}

TEST(GridBatteryVpp, RampsTowardItsReferenceAtItsRampRate) {
    GridBatteryVpp b(battery());
    EXPECT_EQ(b.step(20.0).p_mw, 5.0);
    EXPECT_EQ(b.step(20.0).p_mw, 10.0);
    for (int k = 0; k < 10; ++k) b.step(20.0);
    EXPECT_EQ(b.report().p_mw, 20.0);
    EXPECT_EQ(b.report().p_ref_mw, 20.0);
    EXPECT_EQ(b.step(-100.0).p_mw, 15.0);  // down at the same rate, the rating beyond
}

TEST(GridBatteryVpp, IntegratesEnergyWithItsEfficiencies) {
    GridBatteryVpp b(battery());
    const double e0 = b.report().e_mwh;
    EXPECT_DOUBLE_EQ(e0, 5.0);
    b.step(5.0);  // 5 MW for 1 s in, 0.9 of it stored
    EXPECT_NEAR(b.report().e_mwh - e0, 0.9 * 5.0 / 3600.0, 1e-15);
    GridBatteryVpp d(battery());
    d.step(-5.0);  // 5 MW out costs 5 / 0.8 from the cells
    EXPECT_NEAR(d.report().e_mwh - e0, -5.0 / 0.8 / 3600.0, 1e-15);
    // The report: no baseline, its power is its regulation power, SoC over the band.
    EXPECT_EQ(d.report().p_base_mw, 0.0);
    EXPECT_EQ(d.report().p_total_mw, d.report().p_mw);
    EXPECT_DOUBLE_EQ(d.report().soc, d.report().e_mwh / 10.0);
}

TEST(GridBatteryVpp, SaturatesExactlyAtItsBandEdgeAndReportsNoRoomLeft) {
    GridBatteryOptions o = battery();
    o.soc_initial = 0.999;
    o.ramp_mw_per_s = 1000.0;
    GridBatteryVpp b(o);
    // 50 MW for 1 s stores 0.0125 MWh > the 0.01 MWh left: it charges exactly to full.
    const auto& r = b.step(50.0);
    EXPECT_DOUBLE_EQ(r.e_mwh, r.e_capacity_mwh);
    EXPECT_NEAR(r.p_mw, 0.01 / (0.9 / 3600.0), 1e-9);
    EXPECT_EQ(r.p_ch_max_mw, 0.0);
    EXPECT_EQ(r.p_dis_max_mw, 50.0);
    // Full, it can take nothing more; its converter restarts from zero.
    EXPECT_EQ(b.step(50.0).p_mw, 0.0);
}

TEST(GridBatteryVpp, RefusesBadOptionsNamingTheField) {
    GridBatteryOptions o = battery();
    o.soc_initial = 1.5;
    try {
        GridBatteryVpp b(o);
        FAIL();
    } catch (const core::ConfigError& e) {
        ASSERT_TRUE(e.refusal().has_value());
        EXPECT_EQ(e.refusal()->key, "soc_initial");
    }
    o = battery();
    o.step_s = 0.0;
    EXPECT_THROW(GridBatteryVpp{o}, core::ConfigError);
}

}  // namespace
}  // namespace packetgrid::pem
