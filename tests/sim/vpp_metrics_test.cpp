// SPDX-License-Identifier: MIT
// VppMetrics: the figures a person compares VPP runs by, and the saturation event (SoC
// within 1 % of a bound, or a shortfall over 10 % of |P_ref| held for more than 60 s while the
// power stops moving towards the reference).
#include "packetgrid/sim/vpp_metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace packetgrid::sim {
namespace {

pem::VirtualBatteryReport report(double p_mw, double p_ref_mw, double soc) {
    pem::VirtualBatteryReport r;
    r.p_mw = p_mw;
    r.p_ref_mw = p_ref_mw;
    r.soc = soc;
    r.e_capacity_mwh = 10.0;
    r.e_mwh = soc * 10.0;
    r.p_ch_max_mw = 5.0;
    r.p_dis_max_mw = 5.0;
    return r;
}

TEST(VppMetrics, TrackingErrorsAreOverThePeriods) {
    VppMetrics m(100, 2.0);
    m.add(report(1.0, 1.0, 0.5), 2.0);
    m.add(report(1.0, 2.0, 0.5), 4.0);  // error -1
    m.add(report(3.0, 2.0, 0.5), 6.0);  // error +1
    m.add(report(2.0, 2.0, 0.5), 8.0);
    EXPECT_DOUBLE_EQ(m.tracking_rmse_mw(), std::sqrt(2.0 / 4.0));
    const auto j = m.to_json();
    EXPECT_DOUBLE_EQ(j["tracking_mae_mw"].get<double>(), 0.5);
    EXPECT_DOUBLE_EQ(j["tracking_max_abs_error_mw"].get<double>(), 1.0);
    EXPECT_EQ(j["saturated"], false);
    EXPECT_TRUE(j["first_saturation_s"].is_null());
    EXPECT_EQ(j["p_ref_max_mw"].get<double>(), 2.0);
}

TEST(VppMetrics, SocWithinOnePercentOfABoundIsASaturation) {
    VppMetrics m(1, 1.0);
    m.add(report(0.0, 0.0, 0.5), 1.0);
    m.add(report(0.0, 0.0, 0.985), 2.0);
    EXPECT_FALSE(m.to_json()["saturated"].get<bool>());
    m.add(report(0.0, 0.0, 0.995), 3.0);
    m.add(report(0.0, 0.0, 0.999), 4.0);
    const auto j = m.to_json();
    EXPECT_TRUE(j["saturated"].get<bool>());
    EXPECT_EQ(j["first_saturation_s"].get<double>(), 3.0);  // the first one, kept
    EXPECT_DOUBLE_EQ(j["soc_max"].get<double>(), 0.999);
    EXPECT_DOUBLE_EQ(j["soc_start"].get<double>(), 0.5);
}

TEST(VppMetrics, AShortfallMustLastOverAMinute) {
    // Asked for 4 MW, delivering 3 (25 % short, over 2 % of the 5 MW limit), each 2 s.
    VppMetrics m(1, 2.0);
    double t = 0.0;
    for (int k = 0; k < 30; ++k) m.add(report(3.0, 4.0, 0.5), t += 2.0);  // exactly 60 s
    EXPECT_FALSE(m.to_json()["saturated"].get<bool>());
    m.add(report(3.0, 4.0, 0.5), t += 2.0);
    EXPECT_EQ(m.to_json()["first_saturation_s"].get<double>(), t);
    // An overshoot is no shortfall, and delivery in between resets the clock.
    VppMetrics over(1, 2.0);
    for (int k = 0; k < 60; ++k) over.add(report(5.0, 4.0, 0.5), 2.0 * (k + 1));
    EXPECT_FALSE(over.to_json()["saturated"].get<bool>());
    VppMetrics broken(1, 2.0);
    for (int k = 0; k < 60; ++k)
        broken.add(report(k % 20 == 0 ? 4.0 : 3.0, 4.0, 0.5), 2.0 * (k + 1));
    EXPECT_FALSE(broken.to_json()["saturated"].get<bool>());
}

// A step answered at the fleet's ramp: 4 MW asked, delivered at 0.06 MW per 2 s period, so
// the shortfall lasts 100 s but the power moves towards the reference by more than the 0.1 MW
// noise every other period. Stuck at 1 MW short after it, the same fleet saturates within 60 s
// of its last such move (t = 98 s), so at most 62 s after the ramp ends.
TEST(VppMetrics, APowerStillMovingTowardsItsReferenceIsARampNotASaturation) {
    VppMetrics m(1, 2.0);
    double t = 0.0;
    for (int k = 1; k <= 50; ++k) m.add(report(0.06 * k, 4.0, 0.5), t += 2.0);
    EXPECT_FALSE(m.to_json()["saturated"].get<bool>());
    const double stuck_from = t;
    for (int k = 0; k < 40; ++k) m.add(report(3.0, 4.0, 0.5), t += 2.0);
    ASSERT_TRUE(m.first_saturation_s().has_value());
    EXPECT_GT(*m.first_saturation_s(), stuck_from);
    EXPECT_LE(*m.first_saturation_s(), stuck_from + 62.0);
    // A climbing reference followed at the same pace, 1 MW behind for 200 s: not saturated.
    VppMetrics follows(1, 2.0);
    for (int k = 1; k <= 100; ++k) follows.add(report(0.04 * k, 1.0 + 0.04 * k, 0.5), 2.0 * k);
    EXPECT_FALSE(follows.first_saturation_s().has_value());
}

TEST(VppMetrics, CountsRequestsGrantsAndOptOuts) {
    VppMetrics m(10, 2.0);
    auto r = report(0.0, 0.0, 0.5);
    r.requests = 8;
    r.grants = 2;
    r.opted_out = 5;
    m.add(r, 2.0);
    r.opted_out = 1;
    m.add(r, 4.0);
    const auto j = m.to_json();
    EXPECT_EQ(j["requests"].get<int>(), 16);
    EXPECT_DOUBLE_EQ(j["grant_fraction"].get<double>(), 0.25);
    // Device-periods opted out over device-periods: (5 + 1) / (2 x 10).
    EXPECT_DOUBLE_EQ(j["optout_fraction"].get<double>(), 0.3);
}

}  // namespace
}  // namespace packetgrid::sim
