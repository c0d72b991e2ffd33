// SPDX-License-Identifier: MIT
// The aggregator's bookkeeping of shard messages: each (step, shard) counted once, late and
// duplicated copies dropped, an incomplete step closed with its absent shards named.
#include "packetgrid/net/shard_reports.hpp"

#include <gtest/gtest.h>

namespace packetgrid::net {
namespace {

ShardReport report(int shard, int shards, std::int64_t step, std::int64_t p_uw) {
    ShardReport r;
    r.vpp = "pem";
    r.shard = shard;
    r.shards = shards;
    r.step = step;
    r.sums.p_w.units = p_uw;
    r.sums.devices_on = 1;
    r.devices = 10;
    r.totals.count[3] = 1;
    r.totals.power_uw[3] = p_uw;
    return r;
}

TEST(ShardReports, CombineAStepOnceEveryShardHasReportedAndCountEachOnce) {
    ShardReports reports(3);
    EXPECT_EQ(reports.add(report(2, 3, 7, 300)), ShardReports::Outcome::kAccepted);
    EXPECT_EQ(reports.add(report(0, 3, 7, 100)), ShardReports::Outcome::kAccepted);
    EXPECT_FALSE(reports.complete(7));
    // A copy delivered again after a reconnect is not added twice.
    EXPECT_EQ(reports.add(report(0, 3, 7, 100)), ShardReports::Outcome::kDuplicate);
    // The next step's report may arrive before this one completes.
    EXPECT_EQ(reports.add(report(0, 3, 8, 1)), ShardReports::Outcome::kAccepted);
    EXPECT_EQ(reports.add(report(1, 3, 7, 200)), ShardReports::Outcome::kAccepted);
    ASSERT_TRUE(reports.complete(7));
    const CombinedStep c = reports.close(7);
    EXPECT_EQ(c.sums.p_w.units, 600);
    EXPECT_EQ(c.sums.devices_on, 3);
    EXPECT_EQ(c.devices, 30);
    EXPECT_EQ(c.totals.count[3], 3);
    EXPECT_EQ(c.totals.power_uw[3], 600);
    EXPECT_TRUE(c.absent.empty());
    EXPECT_EQ(reports.add(report(2, 3, 7, 300)), ShardReports::Outcome::kLate);
    EXPECT_EQ(reports.counters().duplicates, 1);
    EXPECT_EQ(reports.counters().late, 1);
    EXPECT_EQ(reports.counters().accepted, 4);
}

TEST(ShardReports, CloseAnIncompleteStepNamingTheAbsentShards) {
    ShardReports reports(4);
    reports.add(report(1, 4, 5, 10));
    reports.add(report(3, 4, 5, 30));
    const CombinedStep c = reports.close(5);  // the deadline passed: shards 0 and 2 are down
    EXPECT_EQ(c.sums.p_w.units, 40);
    EXPECT_EQ(c.absent, (std::vector<int>{0, 2}));
    // The absent shard's report, when it comes, is late; so is anything of an earlier step.
    EXPECT_EQ(reports.add(report(0, 4, 5, 1)), ShardReports::Outcome::kLate);
    EXPECT_EQ(reports.add(report(0, 4, 4, 1)), ShardReports::Outcome::kLate);
}

TEST(ShardReports, RefuseAnotherShardCountOrAShardOutsideIt) {
    ShardReports reports(2);
    EXPECT_EQ(reports.add(report(0, 3, 1, 1)), ShardReports::Outcome::kRefused);
    EXPECT_EQ(reports.add(report(2, 2, 1, 1)), ShardReports::Outcome::kRefused);
    EXPECT_EQ(reports.counters().refused, 2);
    EXPECT_FALSE(reports.complete(1));
}

// A hostile probe's finding: reports for distinct future steps were all held (60,000 of them
// took the aggregator to 2.7 GB). Only the open step and the next are.
TEST(ShardReports, RefuseAReportPastTheOpenStepAndTheNext) {
    ShardReports reports(2);
    EXPECT_EQ(reports.add(report(0, 2, 5, 1)), ShardReports::Outcome::kAccepted);  // opens 5
    EXPECT_EQ(reports.add(report(1, 2, 6, 1)), ShardReports::Outcome::kAccepted);
    for (std::int64_t step = 7; step < 10'007; ++step)
        ASSERT_EQ(reports.add(report(0, 2, step, 1)), ShardReports::Outcome::kAhead) << step;
    EXPECT_EQ(reports.counters().ahead, 10'000);
    EXPECT_EQ(reports.received(7), 0);
    // Closing the open step moves the window by one: 7 is now the next.
    reports.close(5);
    EXPECT_EQ(reports.add(report(0, 2, 7, 1)), ShardReports::Outcome::kAccepted);
    EXPECT_EQ(reports.add(report(0, 2, 8, 1)), ShardReports::Outcome::kAhead);
    EXPECT_EQ(reports.add(report(0, 2, 4, 1)), ShardReports::Outcome::kLate);
}

TEST(BucketRound, TakesEachShardsRequestsOnce) {
    BucketRound round(2, 9);
    BucketEntries a{"pem", 0, 9, {{1, 1, 10}, {2, 2, 20}}}, b{"pem", 1, 9, {{3, 3, 30}}};
    EXPECT_EQ(round.add(a), ShardReports::Outcome::kAccepted);
    EXPECT_EQ(round.add(a), ShardReports::Outcome::kDuplicate);
    EXPECT_FALSE(round.complete());
    EXPECT_EQ(round.add(BucketEntries{"pem", 1, 8, {}, true, 0}), ShardReports::Outcome::kLate);
    EXPECT_EQ(round.add(BucketEntries{"pem", 1, 10, {}, true, 0}), ShardReports::Outcome::kRefused);
    EXPECT_EQ(round.add(b), ShardReports::Outcome::kAccepted);
    EXPECT_TRUE(round.complete());
    EXPECT_EQ(round.requests().size(), 3u);
}

}  // namespace
}  // namespace packetgrid::net
