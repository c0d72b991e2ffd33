// SPDX-License-Identifier: MIT
// The live server over real sockets on loopback: hostile and broken clients each get an error
// reply or a counted drop, everyone else keeps being served, no granted packet goes
// unaccounted, and the operator API reads and steers it.
#include "packetgrid/net/vpp_server.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <nlohmann/json.hpp>

#include "net_test_support.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/ws_client.hpp"
#include "polling.hpp"

namespace packetgrid::net {
namespace {

using testing::DeviceClient;
using testing::error_of;
using testing::kTimeout;
using Client = DeviceClient;

VppServerOptions server_options() {
    VppServerOptions o;
    o.port = 0;
    o.vpps.front().coordinator.rule = pem::CoordinatorRule::kGrantAll;
    o.credentials = testing::test_credentials();
    o.max_message_bytes = 4096;
    o.io_timeout_s = 10.0;
    return o;
}

Hello hello(std::uint32_t d) {
    return testing::battery_hello(d);
}

nlohmann::json state(VppServer& s) {
    return nlohmann::json::parse(s.state_json());
}

// A well-behaved device on its own connection: still served after each attack.
void expect_served(std::uint16_t port, std::uint32_t device) {
    Client c(port);
    const auto w = c.ask({hello(device)});
    ASSERT_TRUE(std::holds_alternative<Welcome>(w.front()));
    const auto g = c.ask({Request{device, 1, PacketMode::kCharge, 0.5}});
    EXPECT_TRUE(std::holds_alternative<Grant>(g.front())) << encode_frame(g, false);
}

// Before a connection's first accepted hello, anything wrong earns one error and a close
// (a stranger's frame never earns a reply per item); after it, errors are replies and the
// connection stays.
void expect_refused_and_closed(std::uint16_t port, const std::string& frame, ErrorCode code) {
    Client c(port);
    EXPECT_EQ(error_of(c.ask_raw(frame)), code) << frame;
    bool closed = false;
    try {
        closed = !c.ws.receive(kTimeout).has_value() && !c.ws.is_open();
    } catch (const core::IoError&) {
        closed = true;
    }
    EXPECT_TRUE(closed) << frame;
}

TEST(VppServer, MalformedAndUnauthenticatedMessagesGetErrorReplies) {
    VppServer server(server_options());
    server.start();
    const std::uint16_t port = server.port();
    expect_refused_and_closed(port, "{\"v\":1,", ErrorCode::kBadJson);
    expect_refused_and_closed(port,
                              encode_device_frame({Request{9, 1, PacketMode::kCharge, 0.5}}, false),
                              ErrorCode::kNotRegistered);
    expect_refused_and_closed(
        port, encode_device_frame({Hello{9, DeviceKind::kBattery, 5.0, 0.0, "", "guess"}}, false),
        ErrorCode::kUnauthorized);
    // Device 8's credential does not make anyone device 9.
    expect_refused_and_closed(
        port,
        encode_device_frame(
            {Hello{9, DeviceKind::kBattery, 5.0, 0.0, "", testing::device_token(8)}}, false),
        ErrorCode::kUnauthorized);
    expect_refused_and_closed(port,
                              encode_device_frame({Hello{9, DeviceKind::kBattery, 5.0, 0.0,
                                                         "elsewhere", testing::device_token(9)}},
                                                  false),
                              ErrorCode::kUnknownVpp);
    Client good(port);
    ASSERT_TRUE(std::holds_alternative<Welcome>(good.ask({hello(9)}).front()));
    EXPECT_EQ(error_of(good.ask_raw("{\"v\":1,")), ErrorCode::kBadJson);
    EXPECT_EQ(error_of(good.ask_raw(R"({"v":1,"type":"request","device":9})")),
              ErrorCode::kBadMessage);
    EXPECT_EQ(error_of(good.ask({Request{10, 1, PacketMode::kCharge, 0.5}})),
              ErrorCode::kNotRegistered);
    EXPECT_EQ(error_of(good.ask_raw("[]")), ErrorCode::kBadMessage);  // never silence
    expect_served(port, 100);
    const auto s = state(server);
    EXPECT_EQ(s["vpp"]["pem"]["counters"]["errors"], 9);
    EXPECT_EQ(s["server"]["unauthenticated_closes"], 5);
}

TEST(VppServer, DuplicateIdsAndReplayedSequencesAreRefused) {
    VppServer server(server_options());
    server.start();
    Client a(server.port()), b(server.port());
    ASSERT_TRUE(std::holds_alternative<Welcome>(a.ask({hello(1)}).front()));
    EXPECT_EQ(error_of(b.ask({hello(1)})), ErrorCode::kDuplicateDevice);
    ASSERT_TRUE(
        std::holds_alternative<Grant>(a.ask({Request{1, 5, PacketMode::kCharge, 0.5}}).front()));
    EXPECT_EQ(error_of(a.ask({Request{1, 5, PacketMode::kCharge, 0.5}})),
              ErrorCode::kReplayedSequence);
    EXPECT_EQ(error_of(a.ask({Request{1, 4, PacketMode::kCharge, 0.5}})),
              ErrorCode::kReplayedSequence);
    expect_served(server.port(), 101);
}

TEST(VppServer, AnOversizeMessageClosesOnlyThatConnection) {
    VppServer server(server_options());
    server.start();
    Client big(server.port());
    // The server refuses the frame from its header and closes, so the rest of the send may
    // already meet a closed socket (broken pipe); either way the connection ends.
    bool ended = false;
    try {
        big.ws.send(std::string(8192, ' ') + "{}", kTimeout);  // 8 kB > 4 kB limit
        while (big.ws.receive(kTimeout)) {
        }
    } catch (const core::IoError&) {
        ended = true;
    }
    EXPECT_TRUE(ended);
    // When the close frame arrived before the reset, it says "message too big".
    if (big.ws.close_code() != 0) {
        EXPECT_EQ(big.ws.close_code(), 1009);
    }
    expect_served(server.port(), 102);
    EXPECT_EQ(state(server)["server"]["oversize_closes"], 1);
}

TEST(VppServer, AFloodIsRateLimitedAndOthersAreStillServed) {
    auto o = server_options();
    o.max_messages_per_s = 20.0;
    VppServer server(o);
    server.start();
    // The connection's bucket holds a burst of one second's worth (20) from its start and
    // refills at 20/s: from before the connection to the last reply, at most 20 + 20 * t of
    // the 201 messages (the hello and 200 heartbeats) can pass, whatever the machine's load.
    const auto start = std::chrono::steady_clock::now();
    Client flood(server.port());
    ASSERT_TRUE(std::holds_alternative<Welcome>(flood.ask({hello(104)}).front()));
    int limited = 0;
    for (int i = 0; i < 200; ++i) {
        const auto r = flood.ask({Heartbeat{}});
        if (!r.empty() && std::holds_alternative<ProtocolError>(r.front())) ++limited;
    }
    const double took_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    // A loaded machine only loosens the bound (here the round trips take milliseconds, and
    // about 180 are refused).
    EXPECT_GE(limited, 201 - (20.0 + 20.0 * took_s) - 1.0) << "in " << took_s << " s";
    expect_served(server.port(), 103);
    EXPECT_EQ(state(server)["server"]["rate_limited_frames"], limited);
}

TEST(VppServer, ADeviceThatVanishesMidPacketIsAccountedAsLost) {
    VppServer server(server_options());
    server.start();
    {
        Client c(server.port());
        c.ask({hello(7), hello(8)}, true);
        c.ask({Request{7, 1, PacketMode::kCharge, 0.5}, Request{8, 1, PacketMode::kDischarge, 0.5}},
              true);
        // No close frame: the socket just goes away with the client.
    }
    // The server notices the closed socket on its own thread: poll its state for it.
    nlohmann::json s;
    EXPECT_TRUE(packetgrid::testing::eventually([&] {
        s = state(server)["vpp"]["pem"];
        return s["counters"]["packets_lost"] == 2;
    }));
    const auto& c = s["counters"];
    EXPECT_EQ(c["grants"], 2);
    EXPECT_EQ(c["packets_lost"], 2);
    EXPECT_EQ(c["packets_active"], 0);
    EXPECT_EQ(s["devices_online"], 0);
    // The emulator restarts: the same ids come back on a new connection, sequences go on.
    Client again(server.port());
    const auto w = again.ask({hello(7), hello(8)}, true);
    ASSERT_EQ(w.size(), 2u);
    EXPECT_TRUE(std::holds_alternative<Welcome>(w[1]));
    EXPECT_TRUE(std::holds_alternative<Grant>(
        again.ask({Request{7, 2, PacketMode::kCharge, 0.5}}).front()));
}

TEST(VppServer, ARestartedServerTakesItsDevicesBack) {
    auto o = server_options();
    auto first = std::make_unique<VppServer>(o);
    first->start();
    o.port = first->port();
    Client c(o.port);
    c.ask({hello(1)});
    first.reset();  // stop under a live connection
    EXPECT_THROW(
        {
            for (int i = 0; i < 10; ++i)
                c.ask({Request{1, 2u + static_cast<unsigned>(i), PacketMode::kCharge, 0.5}});
        },
        core::IoError);
    VppServer second(o);
    second.start();
    expect_served(o.port, 1);
}

TEST(VppServer, OperatorApiReadsStateAndSetsTheReference) {
    VppServer server(server_options());
    server.start();
    // One request to the operator API: its status, its body in `body`.
    std::string body;
    auto call = [&](const char* method, const char* target, std::string payload,
                    std::string token) {
        HttpRequest r;
        r.port = server.port();
        r.method = method;
        r.target = target;
        r.body = std::move(payload);
        r.bearer_token = std::move(token);
        const HttpResponse res = http_request(r);
        body = res.body;
        return res.status;
    };
    // Fail closed: nothing without a credential but the health check.
    EXPECT_EQ(call("GET", "/healthz", "", ""), 200);
    EXPECT_EQ(call("GET", "/api/state", "", ""), 401);
    EXPECT_EQ(call("GET", "/api/state", "", "guess"), 401);
    EXPECT_EQ(call("GET", "/api/state", "", "view"), 200);
    EXPECT_EQ(nlohmann::json::parse(body)["protocol"], kProtocolVersion);
    EXPECT_EQ(call("GET", "/api/state", "", "op"), 200);
    EXPECT_EQ(call("POST", "/api/reference", R"({"vpp":"pem","p_ref_mw":1.5})", ""), 401);
    // A viewer reads; it cannot steer.
    EXPECT_EQ(call("POST", "/api/reference", R"({"vpp":"pem","p_ref_mw":1.5})", "view"), 403);
    EXPECT_EQ(call("POST", "/api/control", R"({"command":"load_step"})", "view"), 403);
    // The grid link's credential is for /ws/grid only.
    EXPECT_EQ(call("POST", "/api/reference", R"({"vpp":"pem","p_ref_mw":1.5})", "grid"), 401);
    EXPECT_EQ(call("POST", "/api/reference", R"({"vpp":"pem","p_ref_mw":"lots"})", "op"), 400);
    EXPECT_NE(body.find("p_ref_mw"), std::string::npos);
    EXPECT_EQ(call("POST", "/api/reference", R"({"vpp":"pem","p_ref_mw":1.5})", "op"), 200);
    EXPECT_EQ(state(server)["vpp"]["pem"]["p_ref_mw"], 1.5);
    EXPECT_EQ(call("GET", "/nowhere", "", "op"), 404);
}

TEST(VppServer, RefusesBadOptions) {
    auto o = server_options();
    o.io_timeout_s = 0.0;
    EXPECT_THROW(VppServer{o}, core::ConfigError);
    o = server_options();
    o.address = "not-an-address";
    o.allow_plaintext = true;
    VppServer s(o);
    EXPECT_THROW(s.start(), core::ConfigError);
    // Plaintext off loopback is refused, with the reason, unless asked for.
    o = server_options();
    o.address = "0.0.0.0";
    try {
        VppServer refused(o);
        ADD_FAILURE() << "a plaintext bind to 0.0.0.0 was accepted";
    } catch (const core::ConfigError& e) {
        EXPECT_NE(std::string(e.what()).find("--allow-plaintext"), std::string::npos);
    }
    o.allow_plaintext = true;
    EXPECT_NO_THROW(VppServer{o});
    // Devices without credentials only on loopback.
    o.credentials.open_devices = true;
    EXPECT_THROW(VppServer{o}, core::ConfigError);
}

}  // namespace
}  // namespace packetgrid::net

#include "packetgrid/net/grid_protocol.hpp"

namespace packetgrid::net {
namespace {

// Lockstep over real sockets: the state is published once every device has reported, a
// reference releases the step (decisions, then the go), and a refused report is reported to
// the grid side at once rather than left to its timeout.
TEST(VppServer, LockstepPublishesCompleteStepsAndTellsTheGridWhenOneCannotComplete) {
    VppServerOptions o = server_options();
    o.lockstep = true;
    VppServer server(o);
    server.start();
    WsClient grid;
    grid.connect("127.0.0.1", server.port(), "/ws/grid", kTimeout);
    GridMessage hello_msg;
    hello_msg.token = "grid";
    grid.send(encode_grid_message(hello_msg), kTimeout);
    GridServerMessage m;
    std::string why;
    ASSERT_TRUE(parse_grid_server_message(*grid.receive(kTimeout), &m, &why)) << why;
    ASSERT_EQ(m.type, GridServerMessage::Type::kWelcome);
    EXPECT_TRUE(m.lockstep);

    Client dev(server.port());
    dev.ask({hello(1), hello(2)}, true);
    auto status = [](std::uint32_t d, std::uint64_t seq, std::int64_t step, double p_w) {
        Status s;
        s.device = d;
        s.seq = seq;
        s.step = step;
        s.p_w = p_w;
        s.e_cap_j = 1e6;
        return s;
    };
    // Steps 0 and 1 from both devices (step 1 with a request from device 2): state 1 is
    // published, its power the sum of the reports.
    dev.ws.send(encode_device_frame({status(1, 1, 0, 0), status(2, 2, 0, 0), status(1, 3, 1, 5000),
                                     status(2, 4, 1, 0), Request{2, 5, PacketMode::kCharge, 0.5}},
                                    true),
                kTimeout);
    ASSERT_TRUE(parse_grid_server_message(*grid.receive(kTimeout), &m, &why)) << why;
    ASSERT_EQ(m.type, GridServerMessage::Type::kVppState);
    EXPECT_EQ(m.step, 1);
    EXPECT_DOUBLE_EQ(m.report.p_total_mw, 0.005);
    // The reference for step 1 releases it: the decision (grant_all) and the go for step 2.
    GridMessage ref;
    ref.type = GridMessage::Type::kReference;
    ref.vpp = "pem";
    ref.step = 1;
    grid.send(encode_grid_message(ref), kTimeout);
    std::vector<ServerMessage> got;
    ASSERT_TRUE(parse_server_frame(*dev.ws.receive(kTimeout), got, &why)) << why;
    ASSERT_EQ(got.size(), 2u);
    EXPECT_TRUE(std::holds_alternative<Grant>(got[0]));
    EXPECT_EQ(std::get<StepGo>(got[1]).step, 2);
    // A report out of range: refused, and the grid hears why.
    dev.ws.send(encode_device_frame({status(1, 6, 2, 1e300)}, true), kTimeout);
    ASSERT_TRUE(parse_grid_server_message(*grid.receive(kTimeout), &m, &why)) << why;
    EXPECT_EQ(m.type, GridServerMessage::Type::kError);
    EXPECT_NE(m.text.find("refused a device message"), std::string::npos) << m.text;
    EXPECT_NE(m.text.find("p_w"), std::string::npos);
    server.stop();
}

}  // namespace
}  // namespace packetgrid::net
