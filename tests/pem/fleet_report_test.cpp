// SPDX-License-Identifier: MIT
// pem::fleet_report: the virtual-battery report of one period from the fleet's statistics
// before and after it, as the in-process VPP and the VPP server both make it.
#include <gtest/gtest.h>

#include "packetgrid/pem/fleet_vpp.hpp"

namespace packetgrid::pem {
namespace {

FleetStepStats before() {
    FleetStepStats s;
    s.p_base_mw = 3.0;  // the baseline the period's target was built on
    return s;
}

FleetStepStats after() {
    FleetStepStats s;
    s.p_mw = 4.0;
    s.p_base_mw = 3.5;  // the next period's baseline: not this report's
    s.e_mwh = 2.0;
    s.e_capacity_mwh = 8.0;
    s.p_max_mw = 10.0;
    s.p_min_mw = 1.0;
    s.ramp_up_mw_per_s = 0.2;
    s.ramp_down_mw_per_s = 0.3;
    s.devices_on = 7;
    s.opted_out = 2;
    s.optout_events = 1;
    s.qos_violations = 0;
    s.draw_excursions = 3;
    return s;
}

TEST(FleetReport, RegulationPowerIsMeasuredAgainstTheBaselineTheTargetWasBuiltOn) {
    const VirtualBatteryReport r = fleet_report(before(), after(), 0.75, 0.0, 40, 12, 0.0);
    EXPECT_EQ(r.p_total_mw, 4.0);
    EXPECT_EQ(r.p_base_mw, 3.0);
    EXPECT_EQ(r.p_mw, 1.0);  // P - P_base
    EXPECT_EQ(r.p_ref_mw, 0.75);
    EXPECT_EQ(r.e_mwh, 2.0);
    EXPECT_EQ(r.soc, 0.25);
    EXPECT_EQ(r.requests, 40);
    EXPECT_EQ(r.grants, 12);
    EXPECT_EQ(r.devices_on, 7);
    EXPECT_EQ(r.draw_excursions, 3);
}

// The charge ramp is what the arrivals add on top of replacing the ledger's peak expiry
// (0.2 - 0.05 MW/s), never negative; the discharge ramp is the fleet's own.
TEST(FleetReport, ChargeRampIsArrivalsLessTheLedgersPeakExpiry) {
    EXPECT_DOUBLE_EQ(fleet_report(before(), after(), 0.0, 0.0, 0, 0, 0.05).ramp_ch_mw_per_s, 0.15);
    const VirtualBatteryReport r = fleet_report(before(), after(), 0.0, 0.0, 0, 0, 0.5);
    EXPECT_EQ(r.ramp_ch_mw_per_s, 0.0);
    EXPECT_EQ(r.ramp_dis_mw_per_s, 0.3);
}

TEST(FleetReport, LimitsAreMeasuredFromTheNextBaselineAndCappedAtTheOffer) {
    // Up: p_max - p_base(after) = 6.5; down: p_base(after) - p_min = 2.5.
    VirtualBatteryReport r = fleet_report(before(), after(), 0.0, 0.0, 0, 0, 0.0);
    EXPECT_EQ(r.p_ch_max_mw, 6.5);
    EXPECT_EQ(r.p_dis_max_mw, 2.5);
    EXPECT_EQ(r.ramp_ch_mw_per_s, 0.2);
    EXPECT_EQ(r.ramp_dis_mw_per_s, 0.3);
    r = fleet_report(before(), after(), 0.0, 5.0, 0, 0, 0.0);  // a 5 MW offer
    EXPECT_EQ(r.p_ch_max_mw, 5.0);
    EXPECT_EQ(r.p_dis_max_mw, 2.5);
    FleetStepStats full = after();
    full.p_max_mw = 1.0;  // nothing left upward: never a negative limit
    EXPECT_EQ(fleet_report(before(), full, 0.0, 0.0, 0, 0, 0.0).p_ch_max_mw, 0.0);
}

TEST(FleetReport, AnEmptyFleetReportsZeroSoc) {
    FleetStepStats s = after();
    s.e_capacity_mwh = 0.0;
    EXPECT_EQ(fleet_report(before(), s, 0.0, 0.0, 0, 0, 0.0).soc, 0.0);
}

}  // namespace
}  // namespace packetgrid::pem
