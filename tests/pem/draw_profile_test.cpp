// SPDX-License-Identifier: MIT
#include "packetgrid/pem/draw_profile.hpp"

#include <gtest/gtest.h>

namespace packetgrid::pem {
namespace {

TEST(DrawProfile, MeanIsOneAndCumulativeIntegratesTheMultiplier) {
    const DrawProfile p(DrawProfile::default_hourly(), 5.25);
    EXPECT_NEAR(p.cumulative(86400.0), 86400.0, 1e-6);  // mean 1 over any whole day
    EXPECT_NEAR(p.cumulative(3 * 86400.0), 3 * 86400.0, 1e-6);
    // Trapezoid sums of the multiplier with 1 s steps reproduce the closed-form integral;
    // the multiplier is piecewise linear, so the trapezoid rule is exact up to rounding.
    double sum = 0.0;
    for (int t = 0; t < 20000; ++t) sum += 0.5 * (p.multiplier(t) + p.multiplier(t + 1));
    EXPECT_NEAR(sum, p.cumulative(20000.0), 1e-6);
    // Continuous at a full hour (no step in the baseline).
    EXPECT_NEAR(p.multiplier(2700.0 - 1e-3), p.multiplier(2700.0 + 1e-3), 1e-6);
}

}  // namespace
}  // namespace packetgrid::pem
