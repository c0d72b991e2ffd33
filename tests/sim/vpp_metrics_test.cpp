// SPDX-License-Identifier: MIT
// VppMetrics: the figures a person compares VPP runs by, and the saturation event (SoC
// within 1 % of a bound, or a shortfall over 10 % of |P_ref| held for more than 60 s).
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
