// SPDX-License-Identifier: MIT
// Packet cohorts (docs/pem.md, "Packet cohorts"): the predictive rule's cap on the charge
// granted per decision and the ledger's peak expiry the report's ramp subtracts (the fleet's
// answer to a large step is in cohort_fleet_test.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "packetgrid/pem/coordinator.hpp"

namespace packetgrid::pem {
namespace {

constexpr double kP = 4.5e-3;  // MW per water-heater packet
constexpr int kPacketSteps = 90;

std::vector<PacketRequest> charge_requests(int n, std::uint32_t first = 0) {
    std::vector<PacketRequest> r;
    for (int i = 0; i < n; ++i) r.push_back({first + static_cast<std::uint32_t>(i), 4.5f});
    return r;
}

double granted_mw(const DecisionResult& r) {
    return static_cast<double>(r.charge_grants) * kP;
}

// Target 9 MW over 90 decisions: a share of 0.1 MW per decision, so 1.7 x 0.1 = 0.17 MW (37
// packets of 4.5 kW) however large the gap; with the cap off the gap is met at once.
TEST(CohortCap, ChargeGrantedPerDecisionIsAMultipleOfTheTargetsShare) {
    const auto req = charge_requests(2000);
    std::vector<std::uint8_t> g(req.size());
    CoordinatorOptions o;
    Coordinator capped(o, 1, kPacketSteps, 2.0);
    const DecisionResult r = capped.decide({0, 4.0, 9.0}, req, g);
    EXPECT_LE(granted_mw(r), 1.7 * 9.0 / kPacketSteps + 1e-9);
    EXPECT_GT(granted_mw(r), 1.7 * 9.0 / kPacketSteps - kP);
    o.cohort_cap = 0.0;
    Coordinator uncapped(o, 1, kPacketSteps, 2.0);
    EXPECT_NEAR(granted_mw(uncapped.decide({0, 4.0, 9.0}, req, g)), 5.0, kP / 2 + 1e-9);
}

// A cohort of 0.9 MW granted at decision 0 under a high target (share 1 MW) is replaced in
// full when it expires one packet length later under a low one (share 0.01 MW): the cap never
// cuts what the ledger says is ending now.
TEST(CohortCap, ReplacingWhatExpiresIsAlwaysAllowed) {
    const auto req = charge_requests(400);
    std::vector<std::uint8_t> g(req.size());
    Coordinator c(CoordinatorOptions{}, 1, kPacketSteps, 2.0);
    ASSERT_NEAR(granted_mw(c.decide({0, 89.1, 90.0}, req, g)), 0.9, kP);
    for (std::uint64_t k = 1; k < kPacketSteps; ++k) c.decide({k, 0.9, 0.9}, {}, {});
    EXPECT_NEAR(granted_mw(c.decide({kPacketSteps, 0.9, 0.9}, req, g)), 0.9, kP / 2 + 1e-9);
}

// Grants of 0.3 MW at decisions 10..24 (one 30 s window) and 0.03 MW elsewhere: the peak
// 15-decision mean of the expiring ledger is 0.3 MW per 2 s decision.
TEST(CohortCap, PeakExpiryIsTheLargestWindowMeanOfTheLedger) {
    CoordinatorOptions o;
    o.cohort_cap = 0.0;
    Coordinator c(o, 1, kPacketSteps, 2.0);
    std::vector<std::uint8_t> g(200);
    double p_mw = 0.0;
    for (std::uint64_t k = 0; k < kPacketSteps; ++k) {
        const double add = (k >= 10 && k < 25) ? 0.3 : 0.03;
        const auto req = charge_requests(200, static_cast<std::uint32_t>(k * 200));
        c.decide({k, p_mw, p_mw + add}, req, g);
        p_mw += add;
    }
    const int packets = static_cast<int>(std::lround(0.3 / kP));  // what a decision grants
    EXPECT_NEAR(c.peak_expiry_mw_per_s(), packets * kP / 2.0, 1e-9);
}

}  // namespace
}  // namespace packetgrid::pem
