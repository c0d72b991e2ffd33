// SPDX-License-Identifier: MIT
#include "packetgrid/sim/reference_signal.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace packetgrid::sim {
namespace {

TEST(ReferenceSignal, InterpolatesStepsAndRamps) {
    ReferenceOptions o;
    o.points = {{0, 0}, {10, 0}, {10, 2}, {20, 4}};
    const ReferenceSignal r(o, 1);
    EXPECT_EQ(r.at(-5), 0.0);
    EXPECT_EQ(r.at(9.99), 0.0);
    EXPECT_EQ(r.at(10), 2.0);
    EXPECT_DOUBLE_EQ(r.at(15), 3.0);
    EXPECT_EQ(r.at(100), 4.0);
}

TEST(ReferenceSignal, RegulationStaysWithinItsAmplitudeAndRamp) {
    ReferenceOptions o;
    o.regulation_mw = 2.0;
    o.regulation_start_s = 0;
    o.regulation_end_s = 7200;
    const ReferenceSignal r(o, 7);
    double peak = 0, steepest = 0;
    for (double t = 0; t < 7200; t += 1.0) {
        peak = std::max(peak, std::abs(r.at(t)));
        steepest = std::max(steepest, std::abs(r.at(t + 1) - r.at(t)));
    }
    EXPECT_LE(peak, 2.0 + 1e-12);
    EXPECT_GT(peak, 1.0);  // six components with random phases reach well past half
    // The 60 s taper adds at most amplitude/60 MW/s to the signal's own ramp.
    EXPECT_LE(steepest, r.regulation_max_ramp_mw_per_s() + 2.0 / 60.0 + 1e-9);
    EXPECT_EQ(r.at(7300), 0.0);
}

TEST(ReferenceSignal, RefusesPointsOutOfOrder) {
    ReferenceOptions o;
    o.points = {{10, 0}, {5, 1}};
    core::Refusal why;
    EXPECT_FALSE(o.is_valid(&why));
    EXPECT_NE(why.message().find("non-decreasing"), std::string::npos);
}

}  // namespace
}  // namespace packetgrid::sim
