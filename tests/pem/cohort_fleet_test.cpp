// SPDX-License-Identifier: MIT
// Packet cohorts at fleet level (docs/pem.md, "Packet cohorts"): the paper's fleet under a
// large reference step. An integration test: two 12 h burn-ins of 10,500 devices, about 10 s,
// too slow for the sanitizer build's unit run.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "packetgrid/pem/fleet_vpp.hpp"

namespace packetgrid::pem {
namespace {

constexpr int kPacketSteps = 90;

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
