// SPDX-License-Identifier: MIT
// Packet cohorts (docs/pem.md, "Packet cohorts"): the predictive rule's cap on the charge
// granted per decision, the ledger's peak expiry the report's ramp subtracts, and the fleet's
// answer to a large reference step.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "packetgrid/pem/coordinator.hpp"
#include "packetgrid/pem/fleet_vpp.hpp"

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

// One run of the paper's PEM fleet (10,000 water heaters, 500 batteries, 180 s packets,
// 12 h coordinated burn-in) under a 0 -> 4.5 MW reference step at 300 s, held 35 minutes.
struct StepRun {
    std::vector<double>
        error_mw;  // P - P_ref per 2 s sample, from one packet length after the step
};

StepRun run_step(double cohort_cap) {
    FleetVppOptions o;
    WaterHeaterOptions w;
    w.count = 10000;
    BatteryOptions b;
    b.count = 500;
    o.fleet.water_heaters.push_back(w);
    o.fleet.batteries.push_back(b);
    o.coordinator.cohort_cap = cohort_cap;
    FleetVpp vpp(o, 20190701, nullptr);
    vpp.burn_in();
    StepRun run;
    for (int k = 0; k < 1200; ++k) {
        const double t_s = 2.0 * (k + 1);
        const auto& r = vpp.step(t_s > 300.0 ? 4.5 : 0.0);
        if (t_s > 300.0 + 180.0) run.error_mw.push_back(r.p_mw - r.p_ref_mw);
    }
    return run;
}

int longest_run_below(const std::vector<double>& e, double limit) {
    int run = 0, longest = 0;
    for (double x : e) longest = std::max(longest, run = x < limit ? run + 1 : 0);
    return longest;
}

double autocorrelation(const std::vector<double>& e, std::size_t lag) {
    double mean = 0.0;
    for (double x : e) mean += x;
    mean /= static_cast<double>(e.size());
    double var = 0.0, cov = 0.0;
    for (std::size_t i = 0; i < e.size(); ++i) var += (e[i] - mean) * (e[i] - mean);
    for (std::size_t i = 0; i + lag < e.size(); ++i) cov += (e[i] - mean) * (e[i + lag] - mean);
    return cov / var;
}

// After the first packet length no shortfall of more than 0.15 MW lasts more than 5 samples
// (10 s), and the error has no memory of the packet length: its autocorrelation at a lag of
// 90 samples is below 0.2. A cohort shows as a dip every packet length, so without the cap
// the same run fails both (longest run 15, autocorrelation 0.44 when this was written):
// the bounds separate the two behaviours by a factor of 2-3, not by noise.
TEST(CohortCap, AStepOfThePapersFleetLeavesNoCohortBehind) {
    const StepRun capped = run_step(CoordinatorOptions{}.cohort_cap);
    EXPECT_LE(longest_run_below(capped.error_mw, -0.15), 5);
    EXPECT_LT(autocorrelation(capped.error_mw, kPacketSteps), 0.2);
    const StepRun uncapped = run_step(0.0);
    EXPECT_TRUE(longest_run_below(uncapped.error_mw, -0.15) > 5 ||
                autocorrelation(uncapped.error_mw, kPacketSteps) >= 0.2);
}

}  // namespace
}  // namespace packetgrid::pem
