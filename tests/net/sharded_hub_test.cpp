// SPDX-License-Identifier: MIT
// The sharded VPP's hubs without the network: shards and an aggregator passing their broker
// messages by hand publish the same states and grant the same requests as one whole hub
// fed the same devices, and a missing, duplicated, late or malformed shard message has its
// documented outcome.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>

#include "net_test_support.hpp"
#include "packetgrid/net/aggregator_hub.hpp"
#include "packetgrid/net/broker_subjects.hpp"
#include "packetgrid/net/lockstep_hub.hpp"
#include "packetgrid/net/shard_hub.hpp"
#include "packetgrid/net/shard_protocol.hpp"

namespace packetgrid::net {
namespace {

constexpr std::uint32_t kDevices = 120;
constexpr int kShards = 3;
constexpr double kDeadlineS = 5.0;

HubOptions options() {
    HubOptions o;
    o.credentials = testing::shared_test_credentials(kDevices);
    o.coordinator.rule = pem::CoordinatorRule::kPredictive;
    o.step_offset = 17;
    o.report_deadline_s = kDeadlineS;
    return o;
}
std::unique_ptr<ShardHub> shard_hub(int shard) {
    return std::make_unique<ShardHub>(options(), ShardPlace{shard, kShards});
}
std::unique_ptr<AggregatorHub> aggregator_hub() {
    return std::make_unique<AggregatorHub>(options(), kShards);
}

// A broker message as the server hands it to a hub: with its subject read.
bool deliver_to(
    BrokerPeer& hub, const BrokerMessage& m, double t_s, Replies& out, std::string* why) {
    return hub.broker_message(parse_broker_subject(m.subject), m, t_s, out, why);
}

bool is_battery(std::uint32_t d) {
    return d % 4 == 0;
}
Hello hello(std::uint32_t d) {
    return is_battery(d) ? testing::battery_hello(d) : Hello{d,  DeviceKind::kWaterHeater, 4.5, 0.0,
                                                             "", testing::device_token(d)};
}

using Grants = std::set<std::pair<std::uint32_t, std::uint64_t>>;

// One whole hub and its sharded twin (kShards shards and an aggregator), fed the same
// devices; `deliver` carries broker messages between the twin's parts.
struct Twin {
    LockstepHub whole{options()};
    std::vector<std::unique_ptr<ShardHub>> shards;
    std::unique_ptr<AggregatorHub> aggregator = aggregator_hub();
    std::mt19937_64 rng{7};
    std::uint64_t seq = 1;
    double t_s = 0.0;
    Grants whole_grants, shard_grants;
    std::string last_cutoff;  // the aggregator's last cutoff message
    std::vector<std::int64_t> shard_denies = std::vector<std::int64_t>(kShards, 0);

    Twin() {
        for (int s = 0; s < kShards; ++s) shards.push_back(shard_hub(s));
        Replies r;
        for (std::uint32_t d = 0; d < kDevices; ++d) {
            whole.handle(d + 1, hello(d), t_s, r);
            shard_of(d).handle(d + 1, hello(d), t_s, r);
        }
    }
    ShardHub& shard_of(std::uint32_t d) {
        return *shards[static_cast<std::size_t>(shard_of_device(d, kShards))];
    }
    // Every device's requests (from step 1 on), then its status of `step`, to both.
    void devices_report(std::int64_t step) {
        Replies r;
        std::uniform_real_distribution<double> u(0.0, 1.0);
        for (std::uint32_t d = 0; d < kDevices; ++d) {
            const double rating_w = is_battery(d) ? 5e3 : 4.5e3;
            auto send = [&](const DeviceMessage& m) {
                whole.handle(d + 1, m, t_s, r);
                shard_of(d).handle(d + 1, m, t_s, r);
            };
            if (step > 0 && u(rng) < 0.4)
                send(Request{
                    d, seq++,
                    is_battery(d) && u(rng) < 0.5 ? PacketMode::kDischarge : PacketMode::kCharge,
                    0.5});
            Status s;
            s.device = d;
            s.seq = seq++;
            s.step = step;
            s.p_w = (is_battery(d) ? 2.0 * u(rng) - 1.0 : u(rng)) * rating_w;
            s.p_base_w = 0.3 * rating_w * u(rng);
            s.e_cap_j = 3.6e7;
            s.e_j = s.e_cap_j * u(rng);
            s.p_max_w = rating_w;
            s.ramp_up_w_per_s = 0.1 * rating_w * u(rng);
            send(s);
        }
    }
    // The shards' messages to the aggregator, and the aggregator's to every shard, until
    // none is left; the shards' replies are collected.
    void deliver() {
        for (bool more = true; more;) {
            more = false;
            for (auto& s : shards)
                for (const auto& m : s->take_broker_messages()) {
                    Replies unused;
                    std::string why;
                    EXPECT_TRUE(deliver_to(*aggregator, m, t_s, unused, &why)) << why;
                    more = true;
                }
            for (const auto& m : aggregator->take_broker_messages()) {
                if (m.subject == cutoff_subject("pem")) last_cutoff = m.payload;
                for (int i = 0; i < kShards; ++i) {
                    Replies replies;
                    std::string why;
                    EXPECT_TRUE(
                        deliver_to(*shards[static_cast<std::size_t>(i)], m, t_s, replies, &why))
                        << why;
                    collect(replies, &shard_grants, i);
                }
                more = true;
            }
        }
    }
    void collect(const Replies& replies, Grants* grants, int shard = -1) {
        for (const auto& [c, m] : replies) {
            if (const auto* g = std::get_if<Grant>(&m)) grants->insert({g->device, g->seq});
            if (std::holds_alternative<Deny>(m) && shard >= 0)
                ++shard_denies[static_cast<std::size_t>(shard)];
        }
    }
    void reference(std::int64_t step, double p_ref_mw) {
        Replies replies;
        ASSERT_TRUE(whole.reference(step, p_ref_mw, t_s, replies));
        collect(replies, &whole_grants);
        Replies none;
        ASSERT_TRUE(aggregator->reference(step, p_ref_mw, t_s, none));
        deliver();
    }
};

void expect_same_report(const pem::VirtualBatteryReport& a, const pem::VirtualBatteryReport& b) {
    // Bit for bit: both sum the same integers (docs/scale-out.md, "Sums").
    EXPECT_EQ(a.p_total_mw, b.p_total_mw);
    EXPECT_EQ(a.p_base_mw, b.p_base_mw);
    EXPECT_EQ(a.e_mwh, b.e_mwh);
    EXPECT_EQ(a.e_capacity_mwh, b.e_capacity_mwh);
    EXPECT_EQ(a.p_ch_max_mw, b.p_ch_max_mw);
    EXPECT_EQ(a.p_dis_max_mw, b.p_dis_max_mw);
    EXPECT_EQ(a.ramp_ch_mw_per_s, b.ramp_ch_mw_per_s);
    EXPECT_EQ(a.requests, b.requests);
    EXPECT_EQ(a.grants, b.grants);
}

TEST(ShardedHub, PublishesAndGrantsWhatOneWholeHubDoes) {
    Twin twin;
    std::normal_distribution<double> p_ref(0.0, 0.15);
    twin.devices_report(0);
    twin.deliver();
    for (std::int64_t step = 1; step <= 30; ++step) {
        twin.devices_report(step);
        twin.deliver();
        const auto w = twin.whole.take_published();
        const auto a = twin.aggregator->take_published();
        ASSERT_EQ(w.size(), 1u);
        ASSERT_EQ(a.size(), 1u);
        EXPECT_EQ(w[0].step, a[0].step);
        expect_same_report(w[0].report, a[0].report);
        twin.reference(step, p_ref(twin.rng));
        twin.t_s += 2.0;
    }
    EXPECT_GT(twin.whole_grants.size(), 50u);
    EXPECT_EQ(twin.whole_grants, twin.shard_grants);
    const auto& k = twin.aggregator->counters();
    EXPECT_EQ(k.grants, static_cast<std::int64_t>(twin.whole_grants.size()));
    EXPECT_EQ(k.requests_decided, twin.whole.counters().requests_decided);
    EXPECT_GT(k.cutoff_queries, 0);  // the second round ran
    // Every granted packet is in exactly one of the shards' ledger states.
    for (const auto& s : twin.shards) {
        const auto& c = s->counters();
        EXPECT_EQ(c.grants,
                  c.packets_active + c.packets_completed + c.packets_opted_out + c.packets_lost);
    }
}

// A shard serves its own devices only; an aggregator holds none, so it has no way to take a
// hello at all (the server refuses a device's upgrade there: vpp_server_test.cpp).
TEST(ShardedHub, RefusesDevicesOfOtherShards) {
    auto shard0 = shard_hub(0);
    std::uint32_t elsewhere = 0;
    while (shard_of_device(elsewhere, kShards) == 0) ++elsewhere;
    Replies r;
    shard0->handle(1, hello(elsewhere), 0.0, r);
    ASSERT_TRUE(std::holds_alternative<ProtocolError>(r.back().second));
    EXPECT_EQ(std::get<ProtocolError>(r.back().second).code, ErrorCode::kWrongShard);
    EXPECT_EQ(r.back().first, 1u);
    EXPECT_EQ(shard0->counters().errors_by_code[static_cast<int>(ErrorCode::kWrongShard)], 1);
    static_assert(!std::is_base_of_v<DeviceHub, AggregatorHub>);
}

TEST(ShardedHub, CountsDuplicateLateAndMalformedShardMessagesWithoutAddingThemTwice) {
    Twin twin;
    twin.devices_report(0);
    twin.deliver();
    twin.devices_report(1);
    // Shard 0's report of step 1 arrives twice (a redelivery after a reconnect).
    auto first = twin.shards[0]->take_broker_messages();
    ASSERT_EQ(first.size(), 1u);
    first.push_back(first.front());
    Replies unused;
    std::string why;
    for (const auto& m : first) EXPECT_TRUE(deliver_to(*twin.aggregator, m, 0, unused, &why));
    twin.deliver();
    expect_same_report(twin.whole.take_published().at(0).report,
                       twin.aggregator->take_published().at(0).report);
    EXPECT_EQ(twin.aggregator->counters().broker_duplicates, 1);
    // The same report once its step has closed: late, dropped.
    EXPECT_TRUE(deliver_to(*twin.aggregator, first.front(), 0, unused, &why));
    EXPECT_EQ(twin.aggregator->counters().broker_late, 1);
    // Garbage, and a report on another shard's subject: refused with a reason, counted.
    EXPECT_FALSE(deliver_to(*twin.aggregator,
                            {shard_report_subject("pem", 0), "{\"type\":\"shard_report\""}, 0,
                            unused, &why));
    EXPECT_FALSE(why.empty());
    EXPECT_FALSE(deliver_to(*twin.aggregator,
                            {shard_report_subject("pem", 2), first.front().payload}, 0, unused,
                            &why));
    EXPECT_NE(why.find("subject"), std::string::npos) << why;
    EXPECT_FALSE(deliver_to(*twin.shards[1], {cutoff_subject("pem"), "[]"}, 0, unused, &why));
    EXPECT_EQ(twin.aggregator->counters().broker_refused, 2);
    EXPECT_EQ(twin.shards[1]->counters().broker_refused, 1);
}

TEST(ShardedHub, ClosesAStepWithoutAnAbsentShardWhoseRequestsAreThenDenied) {
    Twin twin;
    twin.devices_report(0);
    twin.deliver();
    twin.devices_report(1);
    twin.deliver();
    twin.aggregator->take_published();
    twin.reference(1, 0.2);
    twin.devices_report(2);
    // Shard 2's report of step 2 is lost: the others' wait for it until the deadline.
    twin.shards[2]->take_broker_messages();
    twin.deliver();
    EXPECT_TRUE(twin.aggregator->take_published().empty());
    Replies none;
    twin.aggregator->tick(twin.t_s + kDeadlineS + 0.1, none);
    const auto p = twin.aggregator->take_published();
    ASSERT_EQ(p.size(), 1u);
    std::int64_t in_shard_2 = 0;
    for (std::uint32_t d = 0; d < kDevices; ++d) in_shard_2 += shard_of_device(d, kShards) == 2;
    EXPECT_EQ(p[0].missing, in_shard_2);  // its last report stood in for its devices
    EXPECT_EQ(twin.aggregator->counters().steps_shards_absent, 1);
    // The cutoff names shard 2 absent: it denies every request of the step, the others
    // grant as the aggregator counted, and its ledger still adds up.
    const std::int64_t denies_before = twin.shard_denies[2];
    const std::int64_t grants_before = twin.shards[2]->counters().grants;
    twin.t_s += kDeadlineS + 0.1;
    ASSERT_TRUE(twin.aggregator->reference(2, 0.5, twin.t_s, none));
    twin.deliver();
    EXPECT_EQ(twin.shards[2]->counters().grants, grants_before);
    EXPECT_GT(twin.shard_denies[2], denies_before);
    std::int64_t shard_grants = 0;
    for (const auto& s : twin.shards) shard_grants += s->counters().grants;
    EXPECT_EQ(shard_grants, twin.aggregator->counters().grants);
}

// A shard started again between two steps (hil restarts one that died): it knows nothing of
// the run, its devices say hello again and report the step they are at, and it takes that
// step up as its first. The decisions live in the aggregator, so from there on the twin
// publishes and grants what the whole hub does again; the last cutoff, sent again, is late
// to it (counted, not refused).
TEST(ShardedHub, AShardStartedAgainMidRunTakesUpTheDevicesStep) {
    Twin twin;
    twin.devices_report(0);
    twin.deliver();
    for (std::int64_t step = 1; step <= 12; ++step) {
        if (step == 7) {
            twin.shards[1] = shard_hub(1);
            Replies r;
            for (std::uint32_t d = 0; d < kDevices; ++d)
                if (shard_of_device(d, kShards) == 1) twin.shards[1]->handle(d + 1, hello(d), 0, r);
            Replies replies;
            std::string why;
            EXPECT_TRUE(deliver_to(*twin.shards[1], {cutoff_subject("pem"), twin.last_cutoff},
                                   twin.t_s, replies, &why))
                << why;
            EXPECT_TRUE(replies.empty());
            EXPECT_EQ(twin.shards[1]->counters().broker_late, 1);
        }
        twin.devices_report(step);
        twin.deliver();
        const auto w = twin.whole.take_published();
        const auto a = twin.aggregator->take_published();
        ASSERT_EQ(w.size(), 1u) << step;
        ASSERT_EQ(a.size(), 1u) << step;
        expect_same_report(w[0].report, a[0].report);
        twin.reference(step, 0.1 * static_cast<double>(step % 4));
        twin.t_s += 2.0;
    }
    EXPECT_EQ(twin.whole_grants, twin.shard_grants);
    EXPECT_EQ(twin.aggregator->counters().steps_shards_absent, 0);
}

// The aggregator killed after publishing step 6's state and started again: the grid's
// reference for step 6 (which the bridge replays) comes first and is held; the shards send
// their undecided reports again a second later; the new aggregator takes step 6 up,
// publishes its state again (the same sums as the whole hub's) and decides it; the grid's
// reference sent again on hearing that state is a duplicate, decided already. The new
// coordinator starts with an empty ledger, so its grants may differ from the whole hub's;
// the shards grant exactly what it counted.
TEST(ShardedHub, AnAggregatorStartedAgainTakesUpTheStepTheShardsHoldUndecided) {
    Twin twin;
    pem::VirtualBatteryReport whole6;
    twin.devices_report(0);
    twin.deliver();
    for (std::int64_t step = 1; step <= 6; ++step) {
        twin.devices_report(step);
        twin.deliver();
        const auto w = twin.whole.take_published();
        ASSERT_EQ(w.size(), 1u);
        whole6 = w[0].report;
        twin.aggregator->take_published();
        if (step < 6) twin.reference(step, 0.2);
        twin.t_s += 2.0;
    }
    std::int64_t granted_before = 0;
    for (const auto& s : twin.shards) granted_before += s->counters().grants;
    twin.aggregator = aggregator_hub();
    Replies none;
    ASSERT_TRUE(twin.aggregator->reference(6, 0.3, twin.t_s, none));  // held
    EXPECT_TRUE(twin.aggregator->take_broker_messages().empty());
    for (auto& s : twin.shards) s->tick(twin.t_s + 1.5, none);  // past their resend interval
    twin.deliver();
    const auto again = twin.aggregator->take_published();
    ASSERT_EQ(again.size(), 1u);
    EXPECT_EQ(again[0].step, 6);
    EXPECT_EQ(again[0].report.p_total_mw, whole6.p_total_mw);  // the same integer sums
    EXPECT_EQ(again[0].report.e_mwh, whole6.e_mwh);
    Replies whole_replies;
    ASSERT_TRUE(twin.whole.reference(6, 0.3, twin.t_s, whole_replies));
    twin.deliver();
    ASSERT_TRUE(twin.aggregator->reference(6, 0.3, twin.t_s, none));  // sent again
    EXPECT_TRUE(twin.aggregator->take_broker_messages().empty());
    std::int64_t granted = -granted_before;
    for (const auto& s : twin.shards) {
        granted += s->counters().grants;
        const auto& c = s->counters();
        EXPECT_EQ(c.grants,
                  c.packets_active + c.packets_completed + c.packets_opted_out + c.packets_lost);
    }
    EXPECT_EQ(granted, twin.aggregator->counters().grants);
    EXPECT_EQ(twin.aggregator->counters().periods, 1);
}

}  // namespace
}  // namespace packetgrid::net
