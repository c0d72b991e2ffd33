// SPDX-License-Identifier: MIT
#include <gtest/gtest.h>

#include <cmath>

#include "packetgrid/pem/pem_policy.hpp"

namespace packetgrid::pem {
namespace {

TEST(Hazard, IsOneOverMttrAtTheSetPointAndMonotone) {
    EXPECT_DOUBLE_EQ(charge_hazard_per_s(0.5, 0.5, 180.0), 1.0 / 180.0);
    EXPECT_DOUBLE_EQ(charge_hazard_per_s(0.3, 0.3, 300.0), 1.0 / 300.0);
    EXPECT_TRUE(std::isinf(charge_hazard_per_s(0.0, 0.5, 180.0)));
    EXPECT_EQ(charge_hazard_per_s(1.0, 0.5, 180.0), 0.0);
    double last = INFINITY;
    for (double z = 0.05; z < 1.0; z += 0.05) {
        const double mu = charge_hazard_per_s(z, 0.5, 180.0);
        EXPECT_LT(mu, last);
        last = mu;
    }
    // (1 - z)/z at z = 0.25 is 3: three times the set-point hazard.
    EXPECT_DOUBLE_EQ(charge_hazard_per_s(0.25, 0.5, 180.0), 3.0 / 180.0);
}

TEST(Hazard, DischargeMirrorsCharge) {
    for (double z : {0.1, 0.4, 0.7, 0.95})
        EXPECT_DOUBLE_EQ(discharge_hazard_per_s(z, 0.5, 180.0),
                         charge_hazard_per_s(1 - z, 0.5, 180.0));
    EXPECT_EQ(discharge_hazard_per_s(0.0, 0.5, 180.0), 0.0);
    EXPECT_TRUE(std::isinf(discharge_hazard_per_s(1.0, 0.5, 180.0)));
}

TEST(Hazard, StepProbability) {
    EXPECT_NEAR(request_probability(1.0 / 180.0, 2.0), 1.0 - std::exp(-2.0 / 180.0), 1e-15);
    EXPECT_EQ(request_probability(INFINITY, 2.0), 1.0);
    EXPECT_EQ(request_probability(0.0, 2.0), 0.0);
}

TEST(PemOptions, RefusesBadValues) {
    PemOptions o;
    core::Refusal why;
    EXPECT_TRUE(o.is_valid(&why));
    o.packet_s = -180;
    EXPECT_FALSE(o.is_valid(&why));
    EXPECT_NE(why.message().find("packet_s"), std::string::npos);
    o = PemOptions{};
    o.reentry_margin = 0.5;
    EXPECT_FALSE(o.is_valid(&why));
}

}  // namespace
}  // namespace packetgrid::pem
