// SPDX-License-Identifier: MIT
#include "packetgrid/core/rng.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace packetgrid::core {
namespace {

// Random123 known-answer vectors for Philox4x32-10 (tests/kat_vectors of the reference
// distribution): counter, key, expected output.
TEST(Philox, MatchesRandom123KnownAnswers) {
    using A4 = std::array<std::uint32_t, 4>;
    using A2 = std::array<std::uint32_t, 2>;
    EXPECT_EQ(philox4x32_10(A4{0, 0, 0, 0}, A2{0, 0}),
              (A4{0x6627e8d5u, 0xe169c58du, 0xbc57ac4cu, 0x9b00dbd8u}));
    EXPECT_EQ(philox4x32_10(A4{~0u, ~0u, ~0u, ~0u}, A2{~0u, ~0u}),
              (A4{0x408f276du, 0x41c83b0eu, 0xa20bc7c6u, 0x6d5451fdu}));
    EXPECT_EQ(philox4x32_10(A4{0x243f6a88u, 0x85a308d3u, 0x13198a2eu, 0x03707344u},
                            A2{0xa4093822u, 0x299f31d0u}),
              (A4{0xd16cfe09u, 0x94fdccebu, 0x5001e420u, 0x24126ea1u}));
}

TEST(RandomStream, IsAPureFunctionOfItsKey) {
    RandomStream a(7, 3, 11, RngPurpose::kTest), b(7, 3, 11, RngPurpose::kTest);
    for (int i = 0; i < 100; ++i) EXPECT_EQ(a.uniform(), b.uniform());
    RandomStream other_entity(7, 4, 11, RngPurpose::kTest), other_step(7, 3, 12, RngPurpose::kTest);
    RandomStream other_purpose(7, 3, 11, RngPurpose::kRequest);
    RandomStream c(7, 3, 11, RngPurpose::kTest);
    const double x = c.uniform();
    EXPECT_NE(x, other_entity.uniform());
    EXPECT_NE(x, other_step.uniform());
    EXPECT_NE(x, other_purpose.uniform());
}

constexpr int kN = 400000;

// Sample-mean tolerances are 5 standard errors (sd / sqrt(n)): a false failure has
// probability below 1e-6 per check, while a wrong distribution moves the mean by far more.
TEST(RandomStream, UniformMomentsAndRange) {
    double sum = 0, sq = 0;
    for (int i = 0; i < kN; ++i) {
        RandomStream r(1, static_cast<std::uint32_t>(i), 0, RngPurpose::kTest);
        const double u = r.uniform();
        ASSERT_GT(u, 0.0);
        ASSERT_LT(u, 1.0);
        sum += u;
        sq += u * u;
    }
    const double mean = sum / kN, var = sq / kN - mean * mean;
    EXPECT_NEAR(mean, 0.5, 5 * std::sqrt(1.0 / 12 / kN));
    EXPECT_NEAR(var, 1.0 / 12, 5 * std::sqrt(1.0 / 180 / kN));  // var of U^2 about 1/180
}

TEST(RandomStream, ExponentialAndNormalMoments) {
    RandomStream r(2, 0, 0, RngPurpose::kTest);
    double se = 0, sn = 0, sn2 = 0;
    for (int i = 0; i < kN; ++i) {
        se += r.exponential();
        const double z = r.normal();
        sn += z;
        sn2 += z * z;
    }
    EXPECT_NEAR(se / kN, 1.0, 5 / std::sqrt(double(kN)));
    EXPECT_NEAR(sn / kN, 0.0, 5 / std::sqrt(double(kN)));
    EXPECT_NEAR(sn2 / kN, 1.0, 5 * std::sqrt(2.0 / kN));  // var of Z^2 is 2
}

class PoissonMoments : public ::testing::TestWithParam<double> {};

TEST_P(PoissonMoments, MeanAndVarianceEqualLambda) {
    const double lambda = GetParam();
    RandomStream r(3, 0, 0, RngPurpose::kTest);
    double s = 0, s2 = 0;
    const int n = 200000;
    for (int i = 0; i < n; ++i) {
        const auto k = static_cast<double>(r.poisson(lambda));
        s += k;
        s2 += k * k;
    }
    const double mean = s / n, var = s2 / n - mean * mean;
    EXPECT_NEAR(mean, lambda, 5 * std::sqrt(lambda / n));
    // var of the sample variance of a Poisson: (lambda + 2 lambda^2) / n.
    EXPECT_NEAR(var, lambda, 5 * std::sqrt((lambda + 2 * lambda * lambda) / n));
}

// 3 exercises inversion, 40 and 500 the PTRS branch.
INSTANTIATE_TEST_SUITE_P(Lambdas, PoissonMoments, ::testing::Values(0.2, 3.0, 40.0, 500.0));

TEST(RandomStream, BelowIsUniformOnItsRange) {
    RandomStream r(4, 0, 0, RngPurpose::kTest);
    std::array<int, 7> counts{};
    const int n = 70000;
    for (int i = 0; i < n; ++i) {
        const auto k = r.below(7);
        ASSERT_LT(k, 7u);
        ++counts[k];
    }
    // Each count is binomial(n, 1/7): sd = sqrt(n p (1-p)) ~ 92.6; 5 sd.
    for (int c : counts) EXPECT_NEAR(c, n / 7.0, 5 * std::sqrt(n * (1.0 / 7) * (6.0 / 7)));
}

}  // namespace
}  // namespace packetgrid::core
