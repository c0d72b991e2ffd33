// SPDX-License-Identifier: MIT
#include "packetgrid/pem/coordinator.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "packetgrid/pem/fleet_vpp.hpp"

namespace packetgrid::pem {
namespace {

constexpr double kP = 4.5e-3;  // MW per water-heater packet

std::vector<PacketRequest> requests(int charge, int discharge) {
    std::vector<PacketRequest> r;
    for (int i = 0; i < charge; ++i) r.push_back({static_cast<std::uint32_t>(i), 4.5f});
    for (int i = 0; i < discharge; ++i)
        r.push_back({static_cast<std::uint32_t>(charge + i), -4.5f});
    return r;
}

DecisionResult decide(CoordinatorRule rule,
                      double measured,
                      double target,
                      const std::vector<PacketRequest>& req,
                      std::uint64_t step = 0) {
    CoordinatorOptions o;
    o.rule = rule;
    Coordinator c(o, 1, 90, 2.0);
    std::vector<std::uint8_t> g(req.size());
    return c.decide({step, measured, target}, req, g);
}

// With more requests than the gap needs, each greedy rule stops within its quantization
// bound of the target (docs/pem.md, "Coordinator rules" and "The error model"): threshold in [T -
// p, T], closest within p/2 (small slack for floating-point sums).
TEST(Coordinator, EachRuleKeepsItsQuantizationBound) {
    const auto req = requests(2000, 2000);
    for (double gap : {0.0, 0.0123, 1.0, -0.77}) {
        const double target = 10.0 + gap;
        const auto th = decide(CoordinatorRule::kThreshold, 10.0, target, req);
        if (gap >= 0) {
            EXPECT_LE(th.p_estimate_mw, target + 1e-9);
            EXPECT_GT(th.p_estimate_mw, target - kP - 1e-9);
        } else {
            EXPECT_GE(th.p_estimate_mw, target - 1e-9);
            EXPECT_LT(th.p_estimate_mw, target + kP + 1e-9);
        }
        const auto cl = decide(CoordinatorRule::kClosestToReference, 10.0, target, req);
        EXPECT_LE(std::abs(cl.p_estimate_mw - target), kP / 2 + 1e-9) << gap;
    }
}

TEST(Coordinator, GrantsNothingWithoutARequestThatHelps) {
    const auto up = requests(100, 0);
    EXPECT_EQ(decide(CoordinatorRule::kClosestToReference, 10.0, 9.0, up).grants, 0);
    const auto down = requests(0, 100);
    EXPECT_EQ(decide(CoordinatorRule::kThreshold, 10.0, 11.0, down).grants, 0);
    EXPECT_EQ(decide(CoordinatorRule::kGrantAll, 10.0, 0.0, up).grants, 100);
}

TEST(Coordinator, PredictiveRuleReplacesThePacketsItKnowsWillExpire) {
    CoordinatorOptions o;
    o.rule = CoordinatorRule::kPredictive;
    const int packet_steps = 5;
    Coordinator c(o, 1, packet_steps, 2.0);
    auto req = requests(400, 0);
    std::vector<std::uint8_t> g(req.size());
    // Step 0: gap of 100 packets; they are granted and recorded.
    const auto first = c.decide({0, 10.0, 10.0 + 100 * kP}, req, g);
    EXPECT_EQ(first.grants, 100);
    // Steps 1-4: on target, nothing expiring.
    for (std::uint64_t k = 1; k < packet_steps; ++k)
        EXPECT_EQ(c.decide({k, 10.0 + 100 * kP, 10.0 + 100 * kP}, req, g).grants, 0);
    // Step 5: the metered power is still on target, but the 100 packets of step 0 end now:
    // the predictive rule re-grants them; closest-to-reference would not.
    const auto fifth = c.decide({packet_steps, 10.0 + 100 * kP, 10.0 + 100 * kP}, req, g);
    EXPECT_NEAR(fifth.p_expiring_mw, 100 * kP, 1e-9);
    EXPECT_EQ(fifth.grants, 100);
    EXPECT_EQ(
        decide(CoordinatorRule::kClosestToReference, 10.0 + 100 * kP, 10.0 + 100 * kP, req).grants,
        0);
}

TEST(Coordinator, HonoursTheGrantAndRampCaps) {
    const auto req = requests(1000, 0);
    CoordinatorOptions o;
    o.max_grants_per_step = 7;
    Coordinator c(o, 1, 90, 2.0);
    std::vector<std::uint8_t> g(req.size());
    EXPECT_EQ(c.decide({0, 0.0, 5.0}, req, g).grants, 7);
    CoordinatorOptions r;
    r.max_ramp_mw_per_s = 0.045;  // 0.09 MW per 2 s decision = 20 packets
    Coordinator cr(r, 1, 90, 2.0);
    EXPECT_EQ(cr.decide({0, 0.0, 5.0}, req, g).grants, 20);
}

TEST(Coordinator, DecisionDoesNotDependOnArrivalOrder) {
    auto req = requests(300, 300);
    std::vector<std::uint8_t> g1(req.size()), g2(req.size());
    CoordinatorOptions o;
    Coordinator a(o, 4, 90, 2.0), b(o, 4, 90, 2.0);
    a.decide({3, 10.0, 10.3}, req, g1);
    std::vector<PacketRequest> rev(req.rbegin(), req.rend());
    b.decide({3, 10.0, 10.3}, rev, g2);
    for (std::size_t i = 0; i < req.size(); ++i) EXPECT_EQ(g1[i], g2[req.size() - 1 - i]);
}

TEST(Coordinator, RefusesNonFiniteInputWithAStatus) {
    const auto req = requests(10, 0);
    const auto r = decide(CoordinatorRule::kPredictive, NAN, 1.0, req);
    EXPECT_EQ(r.status, DecisionResult::Status::kBadInput);
    EXPECT_EQ(r.grants, 0);
}

// Fleet-level tracking under each rule, against a constant reference. Expected structure
// (docs/pem.md, "The error model"): threshold sits below the target by about p/2 plus the expiry
// sag N_on p dt / delta; closest-to-reference removes the p/2 but keeps the sag; predictive removes
// the sag, leaving quantization and uncoordinated opt-out changes.
TEST(Coordinator, RulesRankAsTheErrorModelPredicts) {
    double mean[3], rms[3];
    const CoordinatorRule rules[3] = {CoordinatorRule::kThreshold,
                                      CoordinatorRule::kClosestToReference,
                                      CoordinatorRule::kPredictive};
    double sag_mw = 0;
    for (int i = 0; i < 3; ++i) {
        FleetVppOptions o;
        WaterHeaterOptions w;
        w.count = 3000;
        o.fleet.water_heaters.push_back(w);
        o.fleet.burn_in_h = 2.0;
        o.coordinator.rule = rules[i];
        FleetVpp vpp(o, 21, nullptr);
        vpp.burn_in();
        double s = 0, s2 = 0, on = 0;
        const int n = 1800;
        for (int k = 0; k < n; ++k) {
            const auto& r = vpp.step(0.5);
            const double e = r.p_mw - r.p_ref_mw;
            if (k >= 300) {  // skip the first 10 minutes of the step to 0.5 MW
                s += e;
                s2 += e * e;
                on += static_cast<double>(r.devices_on);
            }
        }
        mean[i] = s / (n - 300);
        rms[i] = std::sqrt(s2 / (n - 300));
        if (i == 0) sag_mw = on / (n - 300) * kP * 2.0 / 180.0;
    }
    // Threshold: biased low by at least half the sag.
    EXPECT_LT(mean[0], -0.5 * sag_mw);
    // Closest: the p/2 of quantization goes, the sag stays.
    EXPECT_GT(mean[1], mean[0]);
    // Predictive: the sag goes too; its bias is under a quarter of the sag and its RMS error
    // is the smallest of the three.
    EXPECT_LT(std::abs(mean[2]), 0.25 * sag_mw);
    EXPECT_LT(rms[2], rms[1]);
    EXPECT_LT(rms[2], rms[0]);
}

}  // namespace
}  // namespace packetgrid::pem
