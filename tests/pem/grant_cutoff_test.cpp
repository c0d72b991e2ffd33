// SPDX-License-Identifier: MIT
// The grant cutoff in priority order: the same grants as the rule walked in key order, for
// any split of the requests into holders (shards) and any order within them.
#include "packetgrid/pem/grant_cutoff.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

#include "packetgrid/core/rng.hpp"
#include "packetgrid/pem/coordinator.hpp"

namespace packetgrid::pem {
namespace {

TEST(PriorityKeys, AreTheFirst64BitsOfTheDevicesStream) {
    const PriorityKeys keys(42, 123456789012ull);
    for (std::uint32_t d : {0u, 1u, 77u, 4000000000u}) {
        core::RandomStream s(42, d, 123456789012ull, core::RngPurpose::kPriority);
        EXPECT_EQ(keys(d), s.bits64()) << d;
    }
}

std::vector<KeyedRequest> random_requests(std::mt19937_64& gen, int n, std::uint64_t step) {
    const PriorityKeys keys(9, step);
    std::vector<KeyedRequest> r;
    std::uniform_int_distribution<int> kind(0, 3);
    for (int i = 0; i < n; ++i) {
        const auto device = static_cast<std::uint32_t>(i * 7 + 3);
        const int k = kind(gen);
        // Water heaters of 4.5 kW charging, batteries of 5 kW in both directions, and a few
        // small devices so that sums cross limits at every position.
        const float kw = k == 0 ? 4.5f : k == 1 ? 5.0f : k == 2 ? -5.0f : 0.37f;
        r.push_back({keys(device), device, request_power_uw(kw)});
    }
    return r;
}

// The reference: the rule walked request by request in key order, stopping at its first
// refusal (every rule is a prefix in that order).
std::vector<bool> walk_in_key_order(const CutoffRule& rule, std::vector<KeyedRequest> r) {
    std::vector<std::size_t> order(r.size());
    for (std::size_t i = 0; i < r.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](auto a, auto b) { return r[a] < r[b]; });
    std::vector<bool> granted(r.size(), false);
    std::int64_t k = 0, before = 0;
    for (std::size_t i : order) {
        if (rule.kind == CutoffRule::Kind::kAll) {
            granted[i] = true;
            continue;
        }
        if (rule.kind == CutoffRule::Kind::kNone || r[i].charge() != rule.charge) continue;
        const std::int64_t after = before + std::abs(r[i].power_uw);
        if (!rule.admits(++k, before, after)) break;
        granted[i] = true;
        before = after;
    }
    return granted;
}

// The two rounds over `shards` holders, each with its own requests in its own order.
GrantCutoff sharded_cutoff(const CutoffRule& rule,
                           const std::vector<std::vector<KeyedRequest>>& shards,
                           std::mt19937_64& gen) {
    BucketTotals total;
    for (const auto& s : shards) {
        BucketTotals t;
        for (const auto& q : s) t.add(q);
        total.add(t);
    }
    const CutoffSearch search = find_cutoff_bucket(rule, total);
    std::vector<KeyedRequest> bucket;
    for (const auto& s : shards) {
        const auto part = bucket_requests(s, rule, search);
        bucket.insert(bucket.end(), part.begin(), part.end());
    }
    std::shuffle(bucket.begin(), bucket.end(), gen);  // arrival order of round 2
    return resolve_cutoff(rule, search, bucket);
}

// Gaps from nothing to more than every request, both directions, both rules, with and
// without caps; 1, 2, 3 and 7 holders.
TEST(GrantCutoff, EqualsTheRuleWalkedInKeyOrderForAnySplit) {
    std::mt19937_64 gen(11);
    std::uniform_real_distribution<double> gap_mw(-3.0, 3.0);
    int trials = 0, partial = 0;
    for (int trial = 0; trial < 400; ++trial) {
        const int n = trial % 5 == 0 ? 3 : 1500;
        auto requests = random_requests(gen, n, static_cast<std::uint64_t>(trial));
        const bool closest = trial % 2 == 0;
        const std::int64_t max_grants = trial % 7 == 0 ? 40 : 0;
        const double max_mw = trial % 11 == 0 ? 0.5 : INFINITY;
        const CutoffRule rule =
            make_cutoff_rule(closest, gap_mw(gen), max_grants, max_mw, trial % 97 == 5);
        const auto want = walk_in_key_order(rule, requests);
        for (int shards : {1, 2, 3, 7}) {
            std::vector<std::vector<KeyedRequest>> split(static_cast<std::size_t>(shards));
            std::shuffle(requests.begin(), requests.end(), gen);
            for (std::size_t i = 0; i < requests.size(); ++i)
                split[gen() % static_cast<std::uint64_t>(shards)].push_back(requests[i]);
            const GrantCutoff cut = sharded_cutoff(rule, split, gen);
            const auto reference = walk_in_key_order(rule, requests);
            for (std::size_t i = 0; i < requests.size(); ++i)
                ASSERT_EQ(cut.grants(requests[i]), reference[i])
                    << "trial " << trial << " shards " << shards << " request " << i;
        }
        ++trials;
        const auto granted = std::count(want.begin(), want.end(), true);
        partial += granted > 0 && granted < n;
    }
    EXPECT_EQ(trials, 400);
    EXPECT_GT(partial, 200);  // most trials cut inside the requests, not at an end
}

// A bucket granted whole by the closest rule's exact test, though its totals alone could
// not show it: the cutoff is then the start of the next bucket.
TEST(GrantCutoff, StopsAtTheNextBucketWhenTheClosestRuleTakesAWholeBucket) {
    const std::uint64_t b0 = 0, b1 = std::uint64_t{1} << (64 - kPriorityBucketBits);
    std::vector<KeyedRequest> r = {
        {b0 + 1, 1, 1000000}, {b0 + 2, 2, 1000000}, {b1 + 1, 3, 1000000}};
    // 2 W of requests in bucket 0, gap 1.6 W: S1 + S2 = 3 W < 3.2 W, so both are granted,
    // and the third (S2 + S3 = 5 W) is not; 2 * S(bucket 0) = 4 W >= 3.2 W sends the search
    // to round 2.
    const CutoffRule rule = make_cutoff_rule(true, 1.6e-6, 0, INFINITY, false);
    BucketTotals t;
    for (const auto& q : r) t.add(q);
    const CutoffSearch s = find_cutoff_bucket(rule, t);
    ASSERT_FALSE(s.done);
    EXPECT_EQ(s.bucket, 0);
    const GrantCutoff c = resolve_cutoff(rule, s, bucket_requests(r, rule, s));
    EXPECT_TRUE(c.grants(r[0]));
    EXPECT_TRUE(c.grants(r[1]));
    EXPECT_FALSE(c.grants(r[2]));
}

TEST(GrantCutoff, GrantsOnlyTheDirectionThatCloses) {
    const std::vector<KeyedRequest> r = {{5, 1, 4500000000}, {6, 2, -5000000000}};
    const CutoffRule up = make_cutoff_rule(false, 1.0, 0, INFINITY, false);
    const GrantCutoff c = resolve_cutoff(up,
                                         find_cutoff_bucket(up,
                                                            [&] {
                                                                BucketTotals t;
                                                                for (const auto& q : r) t.add(q);
                                                                return t;
                                                            }()),
                                         {});
    EXPECT_TRUE(c.grants(r[0]));
    EXPECT_FALSE(c.grants(r[1]));
    EXPECT_EQ(make_cutoff_rule(true, 0.0, 0, INFINITY, false).kind, CutoffRule::Kind::kNone);
    EXPECT_EQ(make_cutoff_rule(true, NAN, 0, INFINITY, false).kind, CutoffRule::Kind::kNone);
}

// The coordinator is the one-holder case: its grants are the cutoff's.
TEST(GrantCutoff, IsWhatTheCoordinatorGrants) {
    std::mt19937_64 gen(4);
    CoordinatorOptions o;
    o.rule = CoordinatorRule::kClosestToReference;
    Coordinator c(o, 9, 90, 2.0);
    std::vector<PacketRequest> req;
    for (std::uint32_t d = 0; d < 3000; ++d) req.push_back({d * 7 + 3, d % 3 == 0 ? -5.0f : 4.5f});
    std::vector<std::uint8_t> granted(req.size());
    const DecisionResult r = c.decide({17, 10.0, 11.0}, req, granted);
    const PriorityKeys keys(9, 17);
    std::vector<KeyedRequest> keyed;
    for (const auto& q : req)
        keyed.push_back({keys(q.device), q.device, request_power_uw(q.power_kw)});
    const CutoffRule rule = make_cutoff_rule(true, 1.0, 0, INFINITY, false);
    const auto want = walk_in_key_order(rule, keyed);
    for (std::size_t i = 0; i < req.size(); ++i) ASSERT_EQ(granted[i] != 0, want[i]) << i;
    EXPECT_EQ(r.grants, std::count(want.begin(), want.end(), true));
    EXPECT_NEAR(r.p_estimate_mw, 11.0, 4.5e-3 / 2);
}

}  // namespace
}  // namespace packetgrid::pem
