// SPDX-License-Identifier: MIT
// The NATS connection against a real nats-server (Debian's, installed by
// tools/install-deps.sh), started and stopped by the test.
#include "packetgrid/net/nats_connection.hpp"

#include <gtest/gtest.h>

#include <string>

#include "closed_port.hpp"
#include "nats_test_server.hpp"
#include "polling.hpp"

namespace packetgrid::net {
namespace {

NatsOptions options_for(int port) {
    NatsOptions o;
    o.url = testing::nats_url(port);
    o.connect_timeout_s = testing::kNatsDeadlineS;
    o.reconnect_wait_s = 0.05;
    o.max_reconnects = -1;  // a server restarted on a busy machine may take a while
    return o;
}

TEST(NatsConnection, DeliversPublishedMessagesToSubscribersInOrder) {
    testing::NatsServer server;
    NatsConnection a(options_for(server.port())), b(options_for(server.port()));
    b.subscribe("pg.v1.test.>");
    b.flush(testing::kNatsDeadlineS);  // the subscription reaches the server before a publishes
    for (int i = 0; i < 100; ++i)
        a.publish("pg.v1.test." + std::to_string(i % 3), std::to_string(i));
    a.flush(testing::kNatsDeadlineS);
    BrokerMessage m;
    for (int i = 0; i < 100; ++i) {
        ASSERT_TRUE(b.wait(&m, testing::kNatsDeadlineS)) << i;
        EXPECT_EQ(m.subject, "pg.v1.test." + std::to_string(i % 3));
        EXPECT_EQ(m.payload, std::to_string(i));  // one publisher: its order is kept
    }
    EXPECT_FALSE(b.wait(&m, 0.05));
    EXPECT_GE(a.counters().messages_out, 100u);
    EXPECT_GE(b.counters().messages_in, 100u);
}

TEST(NatsConnection, ABrokerThatIsDownIsAnErrorNamingItsUrl) {
    const packetgrid::testing::ClosedPort down;  // bound, never listening: refused
    NatsOptions o = options_for(down.port());
    o.connect_timeout_s = 0.2;
    try {
        NatsConnection c(o);
        FAIL() << "connected to nothing";
    } catch (const BrokerError& e) {
        EXPECT_NE(std::string(e.what()).find("nats://" + down.address()), std::string::npos)
            << e.what();
    }
}

TEST(NatsConnection, ReconnectsWhenItsServerComesBack) {
    testing::NatsServer server;
    NatsConnection a(options_for(server.port())), b(options_for(server.port()));
    b.subscribe("pg.v1.again");
    b.flush(testing::kNatsDeadlineS);
    server.stop();
    // The client sees its server go when the socket closes: poll for it.
    EXPECT_TRUE(packetgrid::testing::eventually([&] { return !a.connected(); }));
    server.start();  // on the port it had
    BrokerMessage m;
    // Both clients resubscribe and resend on their own; publish until one gets through.
    ASSERT_TRUE(packetgrid::testing::eventually([&] {
        a.publish("pg.v1.again", "hello");
        return b.wait(&m, 0.05);
    }));
    EXPECT_EQ(m.payload, "hello");
    EXPECT_GE(a.counters().reconnects, 1u);
}

// One node of a three-node cluster killed: clients given the node list fail over to the
// others, and subscribers elsewhere in the cluster keep receiving.
TEST(NatsConnection, FailsOverWhenOneNodeOfAThreeNodeClusterDies) {
    // Each node routes to those started before it; the cluster gossips the rest of the mesh.
    testing::NatsServer n1(true), n2(true, {n1.cluster_port()}),
        n3(true, {n1.cluster_port(), n2.cluster_port()});
    NatsOptions o = options_for(n1.port());
    o.url = n1.url() + "," + n2.url() + "," + n3.url();
    NatsOptions on3 = options_for(n3.port());
    NatsConnection publisher(o), subscriber(on3);
    subscriber.subscribe("pg.v1.cluster");
    subscriber.flush(testing::kNatsDeadlineS);
    // Routes form asynchronously: publish until the first message crosses the cluster.
    BrokerMessage m;
    ASSERT_TRUE(packetgrid::testing::eventually([&] {
        publisher.publish("pg.v1.cluster", "before");
        return subscriber.wait(&m, 0.025);
    })) << "the cluster did not form";
    n1.stop();  // the publisher's node
    ASSERT_TRUE(packetgrid::testing::eventually([&] {
        publisher.publish("pg.v1.cluster", "after");
        return subscriber.wait(&m, 0.025) && m.payload == "after";
    })) << "no message after the node died";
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
