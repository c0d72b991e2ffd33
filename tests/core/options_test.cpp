// SPDX-License-Identifier: MIT
#include "packetgrid/core/options.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace packetgrid::core {
namespace {

struct Demo {
    double rate = 1.0;
    bool is_valid(Refusal* why) const {
        PG_CHECK_OPTION(why, rate, rate > 0.0);
        return true;
    }
};

TEST(Options, RefusalNamesFieldValueAndRule) {
    Demo d;
    Refusal why;
    EXPECT_TRUE(d.is_valid(&why));
    d.rate = -2;
    EXPECT_FALSE(d.is_valid(&why));
    EXPECT_EQ(why.message(), "rate = -2 violates rate > 0.0");
    EXPECT_EQ(why.key, "rate");
    EXPECT_EQ(why.value, "-2");
    d.rate = std::nan("");
    EXPECT_FALSE(d.is_valid(nullptr));  // NaN fails every check
}

}  // namespace
}  // namespace packetgrid::core
