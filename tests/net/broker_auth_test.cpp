// SPDX-License-Identifier: MIT
// The sharded VPP's broker as `hil` configures it (packetgrid/hil/broker_config.hpp), on a
// real nats-server: a stranger cannot connect, over NATS or MQTT; each identity publishes and
// reads its own subjects only, so that a subject names its sender. The findings of a hostile
// probe: anyone on the host published shard reports the aggregator took, and an MQTT client
// with no credential read every device's token from the hellos and locked a device out.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "nats_test_server.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/hil/broker_config.hpp"
#include "packetgrid/net/broker_subjects.hpp"
#include "packetgrid/net/mqtt_client.hpp"
#include "packetgrid/net/nats_connection.hpp"
#include "packetgrid/net/shard_protocol.hpp"
#include "test_ca.hpp"
#include "test_support.hpp"

namespace packetgrid::net {
namespace {

namespace fs = std::filesystem;
using testing::kNatsDeadlineS;

constexpr int kShards = 2;

// Two devices enrolled in shard 0 and one in shard 1 (shard_of_device is a fixed hash).
std::vector<std::uint32_t> devices_of_shard(int shard, std::size_t n) {
    std::vector<std::uint32_t> out;
    for (std::uint32_t d = 0; out.size() < n; ++d)
        if (shard_of_device(d, kShards) == shard) out.push_back(d);
    return out;
}

class BrokerAuth : public ::testing::Test {
  protected:
    void SetUp() override {
        a_ = devices_of_shard(0, 2)[0];
        b_ = devices_of_shard(0, 2)[1];
        hil::BrokerUsersSpec spec{{"pem"}, kShards, {{a_, "token-a"}, {b_, "token-b"}}};
        users_ = hil::sharded_vpp_users(spec);
        store_ = ::packetgrid::testing::temp_dir("pg-broker-auth");
        fs::create_directories(store_);
        server_ = testing::NatsServer::with_config(
            "server_name: pg_auth_test\njetstream { store_dir: \"" + store_.string() +
            "\" }\nmqtt { host: 127.0.0.1, port: -1 }\n" + hil::nats_authorization(users_));
        ASSERT_GT(server_->port(), 0);
        const auto mqtt = server_->await_log(R"(Listening for MQTT clients on [^ ]*:(\d+))");
        ASSERT_TRUE(mqtt);
        mqtt_port_ = static_cast<std::uint16_t>(std::stoi((*mqtt)[1]));
    }
    void TearDown() override {
        server_.reset();
        fs::remove_all(store_);
    }

    const hil::BrokerUser& user(const std::string& name) const {
        for (const auto& u : users_)
            if (u.name == name) return u;
        throw std::runtime_error("no user " + name);
    }
    NatsConnection as(const std::string& name) const {
        NatsOptions o;
        o.url = server_->url();
        o.user = name;
        o.password = user(name).password;
        return NatsConnection(o);
    }
    MqttOptions mqtt_as(std::uint32_t device, const std::string& token) const {
        MqttOptions o;
        o.port = mqtt_port_;
        o.client_id = "test-" + std::to_string(device) + "-" + token;
        o.username = std::to_string(device);
        o.password = token;
        o.timeout_s = kNatsDeadlineS;
        return o;
    }
    // The next message on `c`, or "" if none comes: what a subscriber was sent.
    static std::string next(NatsConnection& c) {
        BrokerMessage m;
        return c.wait(&m, kNatsDeadlineS) ? m.payload : std::string();
    }

    std::uint32_t a_ = 0, b_ = 0;
    std::vector<hil::BrokerUser> users_;
    fs::path store_;
    std::unique_ptr<testing::NatsServer> server_;
    std::uint16_t mqtt_port_ = 0;
};

TEST_F(BrokerAuth, AStrangerCannotConnectOverNatsOrMqtt) {
    NatsOptions anonymous;
    anonymous.url = server_->url();
    EXPECT_THROW(NatsConnection{anonymous}, BrokerError);
    NatsOptions wrong = anonymous;
    wrong.user = "aggregator";
    wrong.password = "not-its-password";
    EXPECT_THROW(NatsConnection{wrong}, BrokerError);
    MqttOptions none;
    none.port = mqtt_port_;
    none.timeout_s = kNatsDeadlineS;
    EXPECT_THROW(MqttClient{none}, core::IoError);
    EXPECT_THROW(MqttClient{mqtt_as(a_, "token-b")}, core::IoError);  // b's token, a's name
}

// One shard's identity (stolen, or a shard gone wrong) forging another shard's report and the
// aggregator's cutoff: the broker drops both. Each publisher's messages arrive in order, so a
// message published after the forged one arriving first shows the forged one never did.
TEST_F(BrokerAuth, AShardPublishesOnlyItsOwnSubjects) {
    NatsConnection aggregator = as("aggregator");
    aggregator.subscribe(shard_wildcard("pem"));
    NatsConnection shard0 = as("shard-0");
    shard0.subscribe(cutoff_subject("pem"));
    aggregator.flush(kNatsDeadlineS);
    shard0.flush(kNatsDeadlineS);
    NatsConnection shard1 = as("shard-1");
    shard1.publish(shard_report_subject("pem", 0), "forged report");
    shard1.publish(cutoff_subject("pem"), "forged cutoff");
    shard1.publish(shard_report_subject("pem", 1), "own report");
    shard1.flush(kNatsDeadlineS);
    EXPECT_EQ(next(aggregator), "own report");
    aggregator.publish(cutoff_subject("pem"), "real cutoff");
    aggregator.flush(kNatsDeadlineS);
    EXPECT_EQ(next(shard0), "real cutoff");
}

// A device over MQTT: it cannot read another device's replies or the shard's device traffic
// (where the hellos and their tokens go), nor publish on another device's link.
TEST_F(BrokerAuth, ADeviceReadsAndWritesOnlyItsOwnTopics) {
    MqttClient a(mqtt_as(a_, "token-a"));
    EXPECT_THROW(a.subscribe(device_down_topic("pem", 0, device_link_client(b_))), core::IoError);
    EXPECT_THROW(a.subscribe("pg/v1/pem/dev/#"), core::IoError);
    EXPECT_THROW(a.subscribe(device_up_topic("pem", 0, device_link_client(b_))), core::IoError);
    a.subscribe(device_down_topic("pem", 0, device_link_client(a_)));
    NatsConnection shard0 = as("shard-0");
    shard0.subscribe(device_up_wildcard("pem", 0));
    shard0.flush(kNatsDeadlineS);
    // The probe's lockout: a request with seq 2^53 on another device's link.
    a.publish(device_up_topic("pem", 0, device_link_client(b_)), "forged frame for b");
    a.publish(device_up_topic("pem", 0, device_link_client(a_)), "a's own frame");
    EXPECT_EQ(next(shard0), "a's own frame");
    // The shard's reply reaches the device on its own down topic.
    shard0.publish(device_down_subject(device_up_subject("pem", 0, device_link_client(a_))),
                   "reply");
    shard0.flush(kNatsDeadlineS);
    EXPECT_EQ(a.receive(kNatsDeadlineS).value_or(""), "reply");
}

// Off loopback the broker is reached over TLS only: a nats:// URL to another host is refused
// before anything connects (a password would cross the network in the clear), and over
// tls:// the broker's certificate must chain to the CA given and name the URL's host.
TEST(BrokerTls, APlaintextBrokerOffLoopbackIsRefusedAndTheCertificateNamesTheHost) {
    NatsOptions far;
    far.url = "nats://192.0.2.7:4222";
    far.user = "shard-0";
    far.password = "secret";
    core::Refusal why;
    EXPECT_FALSE(far.is_valid(&why));
    EXPECT_THROW(NatsConnection{far}, core::ConfigError);
    far.url = "nats://127.0.0.1:4222,nats://192.0.2.7:4222";  // one server of a list is enough
    EXPECT_FALSE(far.is_valid());
    far.url = "nats://127.example.com:4222";  // a name, not the loopback address
    EXPECT_FALSE(far.is_valid());
    far.url = "tls://192.0.2.7:4222,nats://127.0.0.1:4222";  // libnats takes TLS for all or none
    EXPECT_FALSE(far.is_valid());
    far.url = "tls://192.0.2.7:4222";
    EXPECT_TRUE(far.is_valid());

    const fs::path dir = ::packetgrid::testing::temp_dir("pg-broker-tls");
    const testing::TestCa ca(dir);
    const auto cert = ca.issue("localhost", "DNS:localhost");
    auto server = testing::NatsServer::with_config(
        "tls { cert_file: \"" + cert.cert.string() + "\", key_file: \"" + cert.key.string() +
        "\" }\nauthorization { users = [ {user: \"a\", password: \"b\"} ] }\n");
    ASSERT_GT(server->port(), 0);
    NatsOptions o;
    o.user = "a";
    o.password = "b";
    o.tls_ca_file = ca.cert.string();
    o.url = "tls://localhost:" + std::to_string(server->port());
    NatsConnection good(o);
    good.publish("x", "y");
    good.flush(kNatsDeadlineS);
    o.url = "tls://127.0.0.1:" + std::to_string(server->port());  // not the name it carries
    EXPECT_THROW(NatsConnection{o}, BrokerError);
    o.url = "tls://localhost:" + std::to_string(server->port());
    o.tls_ca_file.clear();  // the system's CAs do not know the test CA
    EXPECT_THROW(NatsConnection{o}, BrokerError);
    server.reset();
    fs::remove_all(dir);
}

}  // namespace
}  // namespace packetgrid::net
