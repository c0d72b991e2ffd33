// SPDX-License-Identifier: MIT
// The operator's live commands (POST /api/control in the HIL layout): parsing, with clear
// refusals. Their effect on a run: operator_run_test.cpp.

#include "packetgrid/sim/operator_command.hpp"

#include <gtest/gtest.h>

namespace packetgrid::sim {
namespace {

TEST(OperatorCommand, ParsesEachKindAndNamesWhatIsWrong) {
    OperatorCommand c;
    std::string why;
    ASSERT_TRUE(parse_operator_command(R"({"command":"controller","controller":"agc"})", &c, &why));
    EXPECT_EQ(c.kind, OperatorCommand::Kind::kController);
    EXPECT_EQ(c.controller, Controller::kAgc);
    ASSERT_TRUE(parse_operator_command(
        R"({"command":"mpc","horizon_steps":12,"throughput_cost_per_mw":2})", &c, &why));
    EXPECT_EQ(*c.horizon_steps, 12);
    EXPECT_FALSE(c.soc_penalty_per_mwh.has_value());
    EXPECT_FALSE(parse_operator_command(R"({"command":"mpc","horizon_steps":1.5})", &c, &why));
    EXPECT_NE(why.find("horizon_steps"), std::string::npos);
    EXPECT_FALSE(
        parse_operator_command(R"({"command":"agc_gain","area":"int","ki_per_s":7})", &c, &why));
    EXPECT_NE(why.find("ki_per_s"), std::string::npos);
    EXPECT_FALSE(
        parse_operator_command(R"({"command":"controller","controller":"pid"})", &c, &why));
    // A scenario's controller, but not one an operator can switch to.
    EXPECT_FALSE(
        parse_operator_command(R"({"command":"controller","controller":"droop"})", &c, &why));
    EXPECT_FALSE(parse_operator_command(R"({"command":"reboot"})", &c, &why));
    EXPECT_NE(why.find("unknown command"), std::string::npos);
    EXPECT_FALSE(parse_operator_command(R"([1,2])", &c, &why));
}

}  // namespace
}  // namespace packetgrid::sim
