// SPDX-License-Identifier: MIT
// The fleet's summation order (pem::OrderedFleetSum): devices into blocks of
// kFleetBlockDevices of one kind, blocks into the total.
#include "packetgrid/pem/step_sums.hpp"

#include <gtest/gtest.h>

#include "packetgrid/pem/fleet.hpp"

namespace packetgrid::pem {
namespace {

StepSums term(double p_w) {
    StepSums s;
    s.p_w = p_w;
    s.devices_on = 1;
    return s;
}

// Terms chosen so that the order shows in the bits: added one by one, 4096 + 1e20 loses the
// 4096 and what comes after only sees 1e20 - 1e20; summed in blocks, it does not.
TEST(OrderedFleetSum, AddsDevicesIntoBlocksOfOneKindAndBlocksInOrder) {
    OrderedFleetSum sum;
    for (std::int64_t i = 0; i < kFleetBlockDevices; ++i) sum.add_device(false, term(1.0));
    // The next water heater starts the second block: 1e20 - 1e20 + 1 = 1 in it.
    sum.add_device(false, term(1e20));
    sum.add_device(false, term(-1e20));
    sum.add_device(false, term(1.0));
    // A battery starts a block of its own though the last one is not full.
    sum.add_device(true, term(0.5));
    EXPECT_EQ(sum.total().p_w, 4096.0 + 1.0 + 0.5);
    EXPECT_EQ(sum.total().devices_on, kFleetBlockDevices + 4);
    // One flat sum in the same order gives other bits: the blocks matter.
    double flat = 0.0;
    for (std::int64_t i = 0; i < kFleetBlockDevices; ++i) flat += 1.0;
    for (double x : {1e20, -1e20, 1.0, 0.5}) flat += x;
    EXPECT_EQ(flat, 1.5);
}

TEST(OrderedFleetSum, TotalIncludesTheBlockInProgressAndCanBeReadTwice) {
    OrderedFleetSum sum;
    sum.add_device(false, term(2.0));
    EXPECT_EQ(sum.total().p_w, 2.0);
    sum.add_device(false, term(3.0));
    EXPECT_EQ(sum.total().p_w, 5.0);
    sum.add_block(term(10.0));
    EXPECT_EQ(sum.total().p_w, 15.0);
}

TEST(StepSums, StatsAreTheSumsInMwAndMwh) {
    StepSums t;
    t.p_w = 2.5e6;
    t.e_j = 3.6e9;
    t.p_min_w = -1e6;
    t.opted_out = 4;
    FleetStepStats s;
    set_stats_from_sums(t, &s);
    EXPECT_DOUBLE_EQ(s.p_mw, 2.5);
    EXPECT_DOUBLE_EQ(s.e_mwh, 1.0);
    EXPECT_DOUBLE_EQ(s.p_min_mw, -1.0);
    EXPECT_EQ(s.opted_out, 4);
}

}  // namespace
}  // namespace packetgrid::pem
