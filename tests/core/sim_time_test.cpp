// SPDX-License-Identifier: MIT
#include "packetgrid/core/sim_time.hpp"

#include <gtest/gtest.h>

namespace packetgrid::core {
namespace {

TEST(SimTime, ConvertsAndCountsWholeSteps) {
    EXPECT_EQ(SimTime::from_seconds(0.01).us, 10000);
    EXPECT_EQ(SimTime::from_seconds(2.0).seconds(), 2.0);
    EXPECT_EQ(steps_per(SimTime::from_seconds(180), SimTime::from_seconds(2)), 90);
    EXPECT_EQ(steps_per(SimTime::from_seconds(5), SimTime::from_seconds(2)), -1);
    EXPECT_EQ(steps_per(SimTime::from_seconds(0), SimTime::from_seconds(2)), -1);
    // 450,000 steps of 10 ms land exactly on 75 min: the reason time is an integer.
    EXPECT_EQ((450000 * SimTime::from_seconds(0.01)).us, SimTime::from_seconds(4500).us);
}

TEST(SimTime, WholeMicrosecondCheck) {
    EXPECT_TRUE(is_whole_us(2.0));
    EXPECT_TRUE(is_whole_us(0.01));
    EXPECT_FALSE(is_whole_us(1e-7));
    EXPECT_FALSE(is_whole_us(-1.0));
    EXPECT_FALSE(is_whole_us(std::nan("")));
}

}  // namespace
}  // namespace packetgrid::core
