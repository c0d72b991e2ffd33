// SPDX-License-Identifier: MIT
// Which channel answers what, over real sockets: a route no channel serves is a 404 over HTTP
// and at a WebSocket upgrade; a server that has no channel for a peer (an aggregator's
// devices, a shard's grid side) refuses its upgrade with the reason; the operator's reference
// is a conflict where the grid side decides each step; and device links through the broker
// that a refusal closed are forgotten even when the durable state held the refusal.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

#include "nats_test_server.hpp"
#include "net_test_support.hpp"
#include "packetgrid/net/broker_subjects.hpp"
#include "packetgrid/net/nats_connection.hpp"
#include "packetgrid/net/vpp_server.hpp"
#include "packetgrid/net/ws_client.hpp"
#include "polling.hpp"
#include "test_support.hpp"

namespace packetgrid::net {
namespace {

using testing::kTimeout;
using testing::NatsServer;

VppServerOptions server_options() {
    VppServerOptions o;
    o.port = 0;
    o.credentials = testing::test_credentials();
    o.io_timeout_s = 10.0;
    return o;
}

// A WebSocket upgrade request to `target`, answered as plain HTTP: a refusal's status and
// body are what the client reads.
HttpResponse upgrade(std::uint16_t port, const std::string& target) {
    HttpRequest r;
    r.port = port;
    r.target = target;
    r.timeout_s = kTimeout;
    r.headers = {{"Connection", "Upgrade"},
                 {"Upgrade", "websocket"},
                 {"Sec-WebSocket-Version", "13"},
                 {"Sec-WebSocket-Key", "dGhlIHNhbXBsZSBub25jZQ=="}};
    return http_request(r);
}

HttpResponse post_reference(std::uint16_t port) {
    HttpRequest r;
    r.port = port;
    r.method = "POST";
    r.target = "/api/reference";
    r.body = R"({"vpp":"pem","p_ref_mw":1.5})";
    r.bearer_token = "op";
    r.timeout_s = kTimeout;
    return http_request(r);
}

TEST(ServerRoutes, ARouteNoChannelServesIsNotFoundOverHttpAndAtTheUpgrade) {
    VppServer server(server_options());
    server.start();
    HttpRequest get;
    get.port = server.port();
    get.target = "/nowhere";
    get.bearer_token = "op";
    const HttpResponse plain = http_request(get);
    EXPECT_EQ(plain.status, 404);
    EXPECT_EQ(plain.body, "{\"error\":\"no such route\"}\n");
    const HttpResponse ws = upgrade(server.port(), "/ws/nowhere");
    EXPECT_EQ(ws.status, 404);
    EXPECT_EQ(ws.body, "{\"error\":\"no such route\"}\n");
    // The routes that are served still are.
    EXPECT_EQ(upgrade(server.port(), "/ws/device").status, 101);
}

TEST(ServerRoutes, InLockstepTheOperatorsReferenceIsAConflictAndChangesNothing) {
    VppServerOptions o = server_options();
    o.lockstep = true;
    VppServer server(o);
    server.start();
    const HttpResponse r = post_reference(server.port());
    EXPECT_EQ(r.status, 409);
    EXPECT_NE(r.body.find("lockstep"), std::string::npos) << r.body;
    EXPECT_FALSE(server.set_reference("pem", 1.5));
    EXPECT_EQ(nlohmann::json::parse(server.state_json())["vpp"]["pem"]["p_ref_mw"], 0.0);
}

TEST(ServerRoutes, AnAggregatorRefusesDevicesAndAShardTheGridSideAtTheUpgrade) {
    NatsServer nats;
    VppServerOptions a = server_options();
    a.role = HubRole::kAggregator;
    a.shards = 1;
    a.nats.url = nats.url();
    VppServer aggregator(a);
    aggregator.start();
    const HttpResponse devices = upgrade(aggregator.port(), "/ws/device");
    EXPECT_EQ(devices.status, 404);
    EXPECT_NE(devices.body.find("aggregator"), std::string::npos) << devices.body;

    VppServerOptions s = server_options();
    s.role = HubRole::kShard;
    s.shard = 0;
    s.shards = 1;
    s.nats.url = nats.url();
    VppServer shard(s);
    shard.start();
    const HttpResponse grid = upgrade(shard.port(), "/ws/grid");
    EXPECT_EQ(grid.status, 404);
    EXPECT_NE(grid.body.find("shard"), std::string::npos) << grid.body;
    const HttpResponse reference = post_reference(shard.port());
    EXPECT_EQ(reference.status, 409);
    EXPECT_NE(reference.body.find("aggregator"), std::string::npos) << reference.body;
}

// A stranger publishing on many device subjects of a shard with a durable state: each link's
// refusal waits for the state's next commit, and the link is forgotten once it is out, so the
// links held come back to none (before, a link closed that late stayed held for ever).
TEST(ServerRoutes, BrokerLinksARefusalClosedAreForgottenAfterTheDurableStateHeldIt) {
    NatsServer nats;
    const auto dir = packetgrid::testing::temp_dir("pg-routes-durable");
    std::filesystem::create_directories(dir);
    VppServerOptions s = server_options();
    s.role = HubRole::kShard;
    s.shard = 0;
    s.shards = 1;
    s.nats.url = nats.url();
    s.devices_over_broker = true;
    s.state_file = dir / "state.sqlite";
    VppServer shard(s);
    shard.start();

    NatsOptions c;
    c.url = nats.url();
    NatsConnection stranger(c);
    stranger.subscribe(device_down_subject(device_up_wildcard("pem", 0)));
    stranger.flush(kTimeout);
    constexpr int kLinks = 20;
    Hello forged = testing::battery_hello(1);
    forged.token = "not-the-device's";
    for (int i = 0; i < kLinks; ++i)
        stranger.publish(device_up_subject("pem", 0, "stranger-" + std::to_string(i)),
                         encode_device_frame({forged}, false));
    stranger.flush(kTimeout);

    // Every link hears its refusal.
    int refused = 0;
    BrokerMessage m;
    while (refused < kLinks && stranger.wait(&m, packetgrid::testing::kHangDeadlineS)) ++refused;
    EXPECT_EQ(refused, kLinks);
    auto server_block = [&] { return nlohmann::json::parse(shard.state_json())["server"]; };
    EXPECT_TRUE(packetgrid::testing::eventually([&] {
        const auto b = server_block();
        return b["broker_device_links"] == kLinks && b["broker_device_links_open"] == 0;
    })) << server_block().dump();
    std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace packetgrid::net
