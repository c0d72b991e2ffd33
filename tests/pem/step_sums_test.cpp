// SPDX-License-Identifier: MIT
// The step sums: one rounding per device term into fixed units, then integer sums that are
// the same in any order.
#include "packetgrid/pem/step_sums.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "packetgrid/pem/fleet.hpp"

namespace packetgrid::pem {
namespace {

TEST(ToFixed, RoundsToNearestWithTiesToEvenLikeLlrint) {
    EXPECT_EQ(to_fixed(0.0), 0);
    EXPECT_EQ(to_fixed(2.5), 2);
    EXPECT_EQ(to_fixed(3.5), 4);
    EXPECT_EQ(to_fixed(-2.5), -2);
    EXPECT_EQ(to_fixed(-2.6), -3);
    EXPECT_EQ(to_fixed(1e13 + 0.4), 10000000000000);
    // Against the library over the whole range the sums use (|x| < 2^51).
    std::mt19937_64 gen(7);
    std::uniform_real_distribution<double> exponent(-3.0, 15.3);
    for (int k = 0; k < 100000; ++k) {
        const double x = (k % 2 ? -1.0 : 1.0) * std::pow(10.0, exponent(gen));
        ASSERT_EQ(to_fixed(x), std::llrint(x)) << x;
    }
}

StepTerms device(double p_w, double e_j) {
    StepTerms t;
    t.p_w = p_w;
    t.e_j = e_j;
    t.devices_on = 1;
    return t;
}

// Terms chosen so that floating-point order shows in the bits (1e10 + 1e-3 - 1e10 is not
// 1e-3 in double): as integers every order and split agrees.
TEST(StepSums, AreTheSameInAnyOrderAndSplit) {
    std::vector<StepTerms> terms;
    std::mt19937_64 gen(3);
    std::uniform_real_distribution<double> power(-5000.0, 5000.0), energy(0.0, 5e7);
    for (int k = 0; k < 5000; ++k) terms.push_back(device(power(gen), energy(gen)));
    terms.push_back(device(1e7, 1e10));
    terms.push_back(device(-1e7, -1e10));
    StepSums forward;
    for (const auto& t : terms) forward.add(t);
    for (int trial = 0; trial < 5; ++trial) {
        std::shuffle(terms.begin(), terms.end(), gen);
        StepSums parts[3];
        for (std::size_t k = 0; k < terms.size(); ++k) parts[k % 3].add(terms[k]);
        StepSums total;
        for (int s : {2, 0, 1}) total.add(parts[s]);
        ASSERT_EQ(total, forward) << trial;
    }
    EXPECT_EQ(forward.devices_on, 5002);
}

// Each device's term is rounded once to 1 uW and 1 mJ, so a sum of n terms is within n/2
// units of the exact sum of the doubles.
TEST(StepSums, AreWithinHalfAUnitPerDeviceOfTheExactSum) {
    StepSums s;
    long double exact_w = 0, exact_j = 0;
    std::mt19937_64 gen(5);
    std::uniform_real_distribution<double> power(0.0, 5000.0), energy(0.0, 5e7);
    const int n = 10000;
    for (int k = 0; k < n; ++k) {
        const StepTerms t = device(power(gen), energy(gen));
        s.add(t);
        exact_w += t.p_w;
        exact_j += t.e_j;
    }
    EXPECT_LE(std::abs(static_cast<long double>(s.p_w.units) / 1e6L - exact_w), n * 0.5e-6L);
    EXPECT_LE(std::abs(static_cast<long double>(s.e_j.units) / 1e3L - exact_j), n * 0.5e-3L);
}

// Adding and subtracting round symmetrically, so x subtracted from a sum is -x added.
TEST(Fixed, SubtractingIsAddingTheNegative) {
    FixedPower a, b;
    for (double x : {2.5e-6, 3.5e-6, 1234.5678901, 4500.0000005}) {
        a -= x;
        b += -x;
    }
    EXPECT_EQ(a, b);
}

// A sum past int64 wraps (defined, still order-free) instead of overflowing.
TEST(StepSums, WrapInsteadOfOverflowing) {
    StepSums a, b;
    a.p_w.units = std::numeric_limits<std::int64_t>::max();
    b.p_w.units = 1;
    a.add(b);
    EXPECT_EQ(a.p_w.units, std::numeric_limits<std::int64_t>::min());
}

TEST(StepSums, StatsAreTheSumsInMwAndMwh) {
    StepSums t;
    t.p_w.units = 2500000000000;  // 2.5 MW in uW
    t.e_j.units = 3600000000000;  // 1 MWh in mJ
    t.p_min_w.units = -1000000000000;
    t.opted_out = 4;
    FleetStepStats s;
    set_stats_from_sums(t, &s);
    EXPECT_EQ(s.p_mw, 2.5);
    EXPECT_EQ(s.e_mwh, 1.0);
    EXPECT_EQ(s.p_min_mw, -1.0);
    EXPECT_EQ(s.opted_out, 4);
}

TEST(FleetOptions, RefusesAFleetWhoseSumsCouldLeaveInt64) {
    FleetOptions o;
    BatteryOptions b;
    b.count = 100000000;
    b.capacity_kwh = 10000.0;  // 10^8 x 10 MWh: 1,000 TWh of band
    o.batteries.push_back(b);
    core::Refusal why;
    EXPECT_FALSE(o.is_valid(&why));
    EXPECT_NE(why.rule.find("GWh"), std::string::npos) << why.rule;
}

}  // namespace
}  // namespace packetgrid::pem
