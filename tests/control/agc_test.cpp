// SPDX-License-Identifier: MIT
#include "packetgrid/control/agc.hpp"

#include <gtest/gtest.h>

namespace pg = packetgrid;

namespace {

TEST(WaterFill, SplitsByFactorsAndRenormalizesAtLimits) {
    // 0.9 / 0.1 of -50 MW; the second unit's floor is -3 MW, so the first takes the rest.
    const auto s = pg::control::water_fill(-50.0, {0.9, 0.1}, {-60.0, -3.0}, {60.0, 3.0});
    EXPECT_NEAR(s[0], -47.0, 1e-12);
    EXPECT_NEAR(s[1], -3.0, 1e-12);
    const auto even = pg::control::water_fill(-50.0, {0.9, 0.1}, {-60.0, -6.0}, {60.0, 6.0});
    EXPECT_NEAR(even[0], -45.0, 1e-12);
    EXPECT_NEAR(even[1], -5.0, 1e-12);
}

TEST(AreaAgc, SaturatedTierOnePassesItsShareToTierTwo) {
    pg::control::AreaAgcOptions o;
    o.area = "int";
    o.ki_per_s = 0.25;  // ki T = 1: one cycle integrates the whole ACE
    o.participants = {{"battery", 1, 0.9, 0.0}, {"pem", 1, 0.1, 0.0}, {"g2", 2, 1.0, 0.0}};
    pg::control::AreaAgc agc(o, 4.0);
    // The battery cannot charge (lower = 0); the PEM VPP can take 5 MW down.
    std::vector<pg::control::ParticipantState> st = {
        {0.0, 0.0, 50.0, 100.0}, {0.0, -5.0, 5.0, 100.0}, {0.0, -100.0, 100.0, 100.0}};
    std::vector<double> share;
    std::vector<pg::control::AgcLimitEvent> events;
    agc.update(50.0, st, share, &events);
    EXPECT_NEAR(share[0], 0.0, 1e-12);
    EXPECT_NEAR(share[1], -5.0, 1e-12);
    EXPECT_NEAR(share[2], -45.0, 1e-12);
    EXPECT_FALSE(events.empty());
}

TEST(AreaAgc, IntegratorStaysWithinWhatTheUnitsCanReach) {
    pg::control::AreaAgcOptions o;
    o.area = "int";
    o.ki_per_s = 0.25;
    o.participants = {{"g2", 1, 1.0, 0.0}};
    pg::control::AreaAgc agc(o, 4.0);
    // Ramp 0.25 MW/s: 1 MW per 4 s cycle, so a 50 MW ACE moves the command by 1 MW only.
    std::vector<pg::control::ParticipantState> st = {{0.0, -100.0, 100.0, 0.25}};
    std::vector<double> share;
    agc.update(50.0, st, share, nullptr);
    EXPECT_NEAR(agc.integrator_mw(), -1.0, 1e-12);
    EXPECT_NEAR(share[0], -1.0, 1e-12);
}

}  // namespace
