// SPDX-License-Identifier: MIT
// The shard <-> aggregator messages: exact round trips of integers, strict refusals.
#include "packetgrid/net/shard_protocol.hpp"

#include <gtest/gtest.h>

#include <limits>

namespace packetgrid::net {
namespace {

TEST(ShardProtocol, ReportsRoundTripEveryIntegerExactly) {
    ShardReport m;
    m.vpp = "pem";
    m.shard = 2;
    m.shards = 4;
    m.step = 21600;
    m.sums.p_w.units = std::numeric_limits<std::int64_t>::max();
    m.sums.p_min_w.units = std::numeric_limits<std::int64_t>::min();
    m.sums.e_j.units = 123456789012345678;
    m.sums.devices_on = 17;
    m.e_cap.units = 99;
    m.devices = 2500;
    m.missing = 3;
    m.totals.count[5] = 2;
    m.totals.power_uw[5] = 9000000000;
    m.totals.count[pem::kPriorityBuckets + 1023] = 1;
    m.totals.power_uw[pem::kPriorityBuckets + 1023] = 5000000000;
    ShardReport back;
    std::string why;
    ASSERT_TRUE(parse_shard_report(encode(m), &back, &why)) << why;
    EXPECT_EQ(back.sums, m.sums);
    EXPECT_EQ(back.totals, m.totals);
    EXPECT_EQ(back.e_cap, m.e_cap);
    EXPECT_EQ(back.step, m.step);
    EXPECT_EQ(back.shard, 2);
    EXPECT_EQ(back.missing, 3);
}

TEST(ShardProtocol, EntriesQueriesAndCutoffsRoundTrip) {
    BucketEntries e{
        "pem", 1,
        7,     {{std::numeric_limits<std::uint64_t>::max(), 4000000000u, -5000000000}, {0, 0, 1}},
        false, 1023};
    BucketEntries eb;
    std::string why;
    ASSERT_TRUE(parse_bucket_entries(encode(e), &eb, &why)) << why;
    ASSERT_EQ(eb.requests.size(), 2u);
    EXPECT_EQ(eb.requests[0].key, e.requests[0].key);
    EXPECT_EQ(eb.requests[0].device, 4000000000u);
    EXPECT_EQ(eb.requests[0].power_uw, -5000000000);
    EXPECT_FALSE(eb.charge);
    EXPECT_EQ(eb.bucket, 1023);
    CutoffQuery q{"pem", 7, false, 1023}, qb;
    ASSERT_TRUE(parse_cutoff_query(encode(q), &qb, &why)) << why;
    EXPECT_FALSE(qb.charge);
    EXPECT_EQ(qb.bucket, 1023);
    CutoffDecision d;
    d.vpp = "pem";
    d.step = 7;
    d.cutoff.kind = pem::CutoffRule::Kind::kClosest;
    d.cutoff.key = 0xFEDCBA9876543210ull;
    d.cutoff.device = 12;
    CutoffDecision db;
    ASSERT_TRUE(parse_cutoff_decision(encode(d), &db, &why)) << why;
    EXPECT_EQ(db.cutoff.kind, pem::CutoffRule::Kind::kClosest);
    EXPECT_EQ(db.cutoff.key, d.cutoff.key);
    EXPECT_EQ(db.cutoff.device, 12u);
}

TEST(ShardProtocol, RefusesMalformedMessagesNamingWhat) {
    std::string why;
    ShardReport r;
    EXPECT_FALSE(parse_shard_report("not json", &r, &why));
    EXPECT_NE(why.find("JSON"), std::string::npos);
    EXPECT_FALSE(parse_shard_report(R"({"type":"cutoff"})", &r, &why));
    EXPECT_NE(why.find("type"), std::string::npos);
    ShardReport ok;
    ok.vpp = "pem";
    auto j = encode(ok);
    auto bad = j;
    bad.replace(bad.find("\"shard\":0"), 9, "\"shard\":9");  // shard >= shards
    EXPECT_FALSE(parse_shard_report(bad, &r, &why));
    EXPECT_NE(why.find("'shard'"), std::string::npos) << why;
    bad = j;
    bad.replace(bad.find("\"vpp\":\"pem\""), 11, "\"vpp\":\"a.b\"");  // not a subject token
    EXPECT_FALSE(parse_shard_report(bad, &r, &why));
    EXPECT_NE(why.find("'vpp'"), std::string::npos) << why;
    bad = j;
    bad.replace(bad.find("\"totals\":[]"), 11, "\"totals\":[[0,1024,1,1]]");
    EXPECT_FALSE(parse_shard_report(bad, &r, &why));
    EXPECT_NE(why.find("totals"), std::string::npos) << why;
    bad = j;
    bad.replace(bad.find("\"p_w\":0"), 7, "\"p_w\":0.5");  // integers only
    EXPECT_FALSE(parse_shard_report(bad, &r, &why));
    EXPECT_NE(why.find("'p_w'"), std::string::npos) << why;
    BucketEntries e;
    EXPECT_FALSE(parse_bucket_entries(
        R"({"type":"bucket_entries","vpp":"pem","shard":0,"step":1,"charge":true,"bucket":3,"requests":[[1,2]]})",
        &e, &why));
    EXPECT_NE(why.find("request"), std::string::npos) << why;
}

// A hostile probe's finding: two 'totals' entries of INT64_MAX overflowed the sum as it was
// read (UBSan aborted the aggregator). A shard's counts are bounded by 2^32 and its power by
// 2^52 uW, so no sum over 1,024 shards can overflow either.
TEST(ShardProtocol, RefusesTotalsThatCouldOverflowAnySum) {
    ShardReport ok;
    ok.vpp = "pem";
    ok.devices = 10;
    const std::string j = encode(ok);
    ShardReport r;
    std::string why;
    auto with_totals = [&](const std::string& totals) {
        std::string t = j;
        t.replace(t.find("\"totals\":[]"), 11, "\"totals\":" + totals);
        return t;
    };
    EXPECT_FALSE(parse_shard_report(
        with_totals("[[0,0,9223372036854775807,1],[0,0,9223372036854775807,1]]"), &r, &why));
    EXPECT_NE(why.find("totals"), std::string::npos) << why;
    // More requests than a shard can have devices (2^32), even in separate entries.
    EXPECT_FALSE(parse_shard_report(with_totals("[[0,0,4294967296,1],[1,3,1,1]]"), &r, &why));
    EXPECT_NE(why.find("4294967297 requests"), std::string::npos) << why;
    EXPECT_FALSE(parse_shard_report(with_totals("[[0,0,1,4503599627370497]]"), &r, &why));
    EXPECT_TRUE(parse_shard_report(with_totals("[[0,0,6,1],[1,3,5,1]]"), &r, &why)) << why;
    std::string many = j;
    many.replace(many.find("\"devices\":10"), 12, "\"devices\":9223372036854775807");
    EXPECT_FALSE(parse_shard_report(many, &r, &why));
    EXPECT_NE(why.find("'devices'"), std::string::npos) << why;
    BucketEntries e;
    EXPECT_FALSE(parse_bucket_entries(
        R"({"type":"bucket_entries","vpp":"pem","shard":0,"step":1,"charge":true,"bucket":3,"requests":[[1,2,-9223372036854775808]]})",
        &e, &why));
    EXPECT_NE(why.find("request"), std::string::npos) << why;
}

}  // namespace
}  // namespace packetgrid::net
