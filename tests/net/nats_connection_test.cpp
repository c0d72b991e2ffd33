// SPDX-License-Identifier: MIT
// The NATS connection against a real nats-server (Debian's, installed by
// tools/install-deps.sh), started and stopped by the test.
#include "packetgrid/net/nats_connection.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <thread>

#include "nats_test_server.hpp"

namespace packetgrid::net {
namespace {

NatsOptions options_for(int port) {
    NatsOptions o;
    o.url = testing::nats_url(port);
    o.connect_timeout_s = 1.0;
    o.reconnect_wait_s = 0.05;
    return o;
}

TEST(NatsConnection, DeliversPublishedMessagesToSubscribersInOrder) {
    testing::NatsServer server(24301);
    NatsConnection a(options_for(24301)), b(options_for(24301));
    b.subscribe("pg.v1.test.>");
    b.flush(2.0);  // the subscription reaches the server before a publishes
    for (int i = 0; i < 100; ++i)
        a.publish("pg.v1.test." + std::to_string(i % 3), std::to_string(i));
    a.flush(2.0);
    BrokerMessage m;
    for (int i = 0; i < 100; ++i) {
        ASSERT_TRUE(b.wait(&m, 2.0)) << i;
        EXPECT_EQ(m.subject, "pg.v1.test." + std::to_string(i % 3));
        EXPECT_EQ(m.payload, std::to_string(i));  // one publisher: its order is kept
    }
    EXPECT_FALSE(b.wait(&m, 0.05));
    EXPECT_GE(a.counters().messages_out, 100u);
    EXPECT_GE(b.counters().messages_in, 100u);
}

TEST(NatsConnection, ABrokerThatIsDownIsAnErrorNamingItsUrl) {
    NatsOptions o = options_for(24302);  // nothing listens there
    o.connect_timeout_s = 0.2;
    try {
        NatsConnection c(o);
        FAIL() << "connected to nothing";
    } catch (const BrokerError& e) {
        EXPECT_NE(std::string(e.what()).find("nats://127.0.0.1:24302"), std::string::npos)
            << e.what();
    }
}

TEST(NatsConnection, ReconnectsWhenItsServerComesBack) {
    testing::NatsServer server(24303);
    NatsConnection a(options_for(24303)), b(options_for(24303));
    b.subscribe("pg.v1.again");
    b.flush(2.0);
    server.stop();
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    EXPECT_FALSE(a.connected());
    server.start();
    BrokerMessage m;
    // Both clients resubscribe and resend on their own; publish until one gets through.
    bool got = false;
    for (int i = 0; i < 100 && !got; ++i) {
        a.publish("pg.v1.again", "hello");
        got = b.wait(&m, 0.05);
    }
    ASSERT_TRUE(got);
    EXPECT_EQ(m.payload, "hello");
    EXPECT_GE(a.counters().reconnects, 1u);
}

// One node of a three-node cluster killed: clients given the node list fail over to the
// others, and subscribers elsewhere in the cluster keep receiving.
TEST(NatsConnection, FailsOverWhenOneNodeOfAThreeNodeClusterDies) {
    testing::NatsServer n1(24321, 24331, {24332, 24333}), n2(24322, 24332, {24331, 24333}),
        n3(24323, 24333, {24331, 24332});
    NatsOptions o = options_for(24321);
    o.url =
        testing::nats_url(24321) + "," + testing::nats_url(24322) + "," + testing::nats_url(24323);
    NatsOptions on3 = options_for(24323);
    NatsConnection publisher(o), subscriber(on3);
    subscriber.subscribe("pg.v1.cluster");
    subscriber.flush(2.0);
    // Routes form asynchronously: publish until the first message crosses the cluster.
    BrokerMessage m;
    bool crossed = false;
    for (int i = 0; i < 200 && !crossed; ++i) {
        publisher.publish("pg.v1.cluster", "before");
        crossed = subscriber.wait(&m, 0.025);
    }
    ASSERT_TRUE(crossed) << "the cluster did not form";
    n1.stop();  // the publisher's node
    bool after = false;
    for (int i = 0; i < 200 && !after; ++i) {
        publisher.publish("pg.v1.cluster", "after");
        after = subscriber.wait(&m, 0.025) && m.payload == "after";
    }
    ASSERT_TRUE(after) << "no message after the node died";
    EXPECT_TRUE(publisher.connected());
    EXPECT_GE(publisher.counters().reconnects, 1u);
}

TEST(NatsOptions, RefuseAUrlThatIsNotNats) {
    NatsOptions o;
    o.url = "http://127.0.0.1:4222";
    core::Refusal why;
    EXPECT_FALSE(o.is_valid(&why));
    EXPECT_EQ(why.key, "url");
    EXPECT_THROW(NatsConnection c(o), core::ConfigError);
}

}  // namespace
}  // namespace packetgrid::net
