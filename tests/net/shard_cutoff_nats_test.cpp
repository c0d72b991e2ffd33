// SPDX-License-Identifier: MIT
// The grant cutoff's two rounds between shards and an aggregator over a real nats-server:
// the same grants as one coordinator deciding on all the requests, for 1, 2 and 4 shards.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "nats_test_server.hpp"
#include "packetgrid/net/shard_protocol.hpp"
#include "packetgrid/pem/coordinator.hpp"

namespace packetgrid::net {
namespace {

// The test's server, on a port it picked.
int g_port = 0;

NatsOptions options() {
    NatsOptions o;
    o.url = testing::nats_url(g_port);
    return o;
}

template <class Parse, class Message>
void take(NatsConnection& c, Parse parse, Message* out) {
    BrokerMessage m;
    ASSERT_TRUE(c.wait(&m, testing::kNatsDeadlineS)) << "no message";
    std::string why;
    ASSERT_TRUE(parse(m.payload, out, &why)) << why << ": " << m.payload;
}

// One step: every shard reports its totals, the aggregator queries the cutoff's bucket,
// the shards send its requests, the aggregator resolves and publishes the cutoff; each shard
// applies it to its own requests. Returns the grants in the order of `all`.
std::vector<bool> decide_over_nats(const pem::CutoffRule& rule,
                                   const std::vector<pem::KeyedRequest>& all,
                                   int shards) {
    NatsConnection aggregator(options());
    aggregator.subscribe(shard_wildcard("pem"));
    std::vector<std::unique_ptr<NatsConnection>> shard;
    std::vector<std::vector<pem::KeyedRequest>> held(static_cast<std::size_t>(shards));
    for (std::size_t i = 0; i < all.size(); ++i)
        held[all[i].device % static_cast<std::uint32_t>(shards)].push_back(all[i]);
    for (int s = 0; s < shards; ++s) {
        shard.push_back(std::make_unique<NatsConnection>(options()));
        shard.back()->subscribe("pg.v1.pem.agg.>");
        shard.back()->flush(testing::kNatsDeadlineS);
    }
    aggregator.flush(testing::kNatsDeadlineS);
    for (int s = 0; s < shards; ++s) {
        ShardReport r;
        r.vpp = "pem";
        r.shard = s;
        r.shards = shards;
        r.step = 5;
        for (const auto& q : held[static_cast<std::size_t>(s)]) r.totals.add(q);
        shard[static_cast<std::size_t>(s)]->publish(shard_report_subject("pem", s), encode(r));
    }
    pem::BucketTotals total;
    for (int s = 0; s < shards; ++s) {
        ShardReport r;
        take(aggregator, parse_shard_report, &r);
        total.add(r.totals);
    }
    const pem::CutoffSearch search = pem::find_cutoff_bucket(rule, total);
    pem::GrantCutoff cutoff = search.cutoff;
    if (!search.done) {
        aggregator.publish(query_subject("pem"),
                           encode(CutoffQuery{"pem", 5, rule.charge, search.bucket}));
        for (int s = 0; s < shards; ++s) {
            CutoffQuery q;
            take(*shard[static_cast<std::size_t>(s)], parse_cutoff_query, &q);
            pem::CutoffSearch theirs;
            theirs.bucket = q.bucket;
            pem::CutoffRule direction;
            direction.charge = q.charge;
            shard[static_cast<std::size_t>(s)]->publish(
                shard_entries_subject("pem", s),
                encode(BucketEntries{
                    "pem", s, 5,
                    pem::bucket_requests(held[static_cast<std::size_t>(s)], direction, theirs),
                    q.charge, q.bucket}));
        }
        std::vector<pem::KeyedRequest> bucket;
        for (int s = 0; s < shards; ++s) {
            BucketEntries e;
            take(aggregator, parse_bucket_entries, &e);
            bucket.insert(bucket.end(), e.requests.begin(), e.requests.end());
        }
        cutoff = pem::resolve_cutoff(rule, search, bucket);
    }
    aggregator.publish(cutoff_subject("pem"), encode(CutoffDecision{"pem", 5, cutoff, {}}));
    std::vector<pem::GrantCutoff> seen(static_cast<std::size_t>(shards));
    for (int s = 0; s < shards; ++s) {
        CutoffDecision d;
        take(*shard[static_cast<std::size_t>(s)], parse_cutoff_decision, &d);
        seen[static_cast<std::size_t>(s)] = d.cutoff;
    }
    std::vector<bool> granted;
    for (const auto& q : all)
        granted.push_back(seen[q.device % static_cast<std::uint32_t>(shards)].grants(q));
    return granted;
}

TEST(ShardCutoffOverNats, GrantsWhatOneCoordinatorGrantsForOneTwoAndFourShards) {
    testing::NatsServer server;
    g_port = server.port();
    std::vector<pem::PacketRequest> requests;
    for (std::uint32_t d = 0; d < 4000; ++d)
        requests.push_back({d * 3 + 1, d % 4 == 0 ? -5.0f : 4.5f});
    for (double gap_mw : {1.3, -0.4, 0.0031}) {
        pem::CoordinatorOptions o;
        o.rule = pem::CoordinatorRule::kPredictive;
        pem::Coordinator one(o, 77, 90, 2.0);
        std::vector<std::uint8_t> want(requests.size());
        const pem::DecisionInput in{5, 10.0, 10.0 + gap_mw};
        one.decide(in, requests, want);
        const pem::PriorityKeys key(77, 5);
        std::vector<pem::KeyedRequest> keyed;
        for (const auto& q : requests)
            keyed.push_back({key(q.device), q.device, pem::request_power_uw(q.power_kw)});
        // The rule an aggregator's coordinator builds for the same input (its caps included).
        pem::Coordinator aggregator(o, 77, 90, 2.0);
        aggregator.begin_period(in);
        const pem::CutoffRule rule = aggregator.cutoff_rule(in);
        for (int shards : {1, 2, 4}) {
            const auto got = decide_over_nats(rule, keyed, shards);
            std::int64_t grants = 0;
            for (std::size_t i = 0; i < requests.size(); ++i) {
                ASSERT_EQ(got[i], want[i] != 0) << "gap " << gap_mw << " shards " << shards;
                grants += got[i];
            }
            EXPECT_GT(grants, 0) << gap_mw;
        }
    }
}

}  // namespace
}  // namespace packetgrid::net
