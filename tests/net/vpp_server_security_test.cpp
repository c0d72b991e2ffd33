// SPDX-License-Identifier: MIT
// The server against the hostile inputs of a security review, over real sockets: each one
// that once crashed, froze, steered or bloated the server, as a regression test.
#include <arpa/inet.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <nlohmann/json.hpp>
#include <thread>

#include "child_process.hpp"
#include "net_test_support.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/grid_protocol.hpp"
#include "packetgrid/net/vpp_server.hpp"
#include "test_support.hpp"

namespace packetgrid::net {
namespace {

using testing::DeviceClient;
using testing::error_of;
using testing::kTimeout;

VppServerOptions server_options() {
    VppServerOptions o;
    o.port = 0;
    o.vpps.front().coordinator.rule = pem::CoordinatorRule::kGrantAll;
    o.credentials = testing::test_credentials();
    o.io_timeout_s = 10.0;
    return o;
}

// A raw TCP connection to the loopback port, for bytes no client of ours would send.
class RawSocket {
  public:
    explicit RawSocket(std::uint16_t port) : fd_(socket(AF_INET, SOCK_STREAM, 0)) {
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_port = htons(port);
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        EXPECT_EQ(connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
        timeval tv{static_cast<time_t>(kTimeout), 0};
        setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    }
    ~RawSocket() { close(fd_); }
    // False once the peer has closed (the send fails).
    bool send_byte(char c) { return ::send(fd_, &c, 1, MSG_NOSIGNAL) == 1; }
    // Whether the peer's end has closed, without waiting.
    bool closed_by_peer() {
        char c;
        const ssize_t n = recv(fd_, &c, 1, MSG_DONTWAIT | MSG_PEEK);
        return n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK);
    }
    void send_all(const std::string& bytes) {
        EXPECT_EQ(::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL),
                  static_cast<ssize_t>(bytes.size()));
    }
    // Everything until the server closes or `until` appears (or kTimeout passes).
    std::string read_until(const std::string& until = "") {
        std::string got;
        char buf[65536];
        while (until.empty() || got.find(until) == std::string::npos) {
            const ssize_t n = recv(fd_, buf, sizeof buf, 0);
            if (n <= 0) break;
            got.append(buf, static_cast<std::size_t>(n));
        }
        return got;
    }

  private:
    int fd_;
};

bool served(std::uint16_t port, std::uint32_t device) {
    DeviceClient c(port);
    const auto w = c.ask({testing::battery_hello(device)});
    return !w.empty() && std::holds_alternative<Welcome>(w.front());
}

// D1: a request for a path that is not UTF-8 once threw out of the 404 that echoed it.
TEST(VppServerSecurity, ARouteThatIsNotUtf8GetsA404AndTheServerLives) {
    VppServer server(server_options());
    server.start();
    RawSocket raw(server.port());
    raw.send_all("GET /\xff\xfe HTTP/1.1\r\nHost: x\r\n\r\n");
    const std::string reply = raw.read_until("}\n");
    EXPECT_EQ(reply.rfind("HTTP/1.1 404", 0), 0u) << reply;
    EXPECT_EQ(reply.find('\xff'), std::string::npos);  // the path is never echoed
    EXPECT_TRUE(served(server.port(), 1));
}

// D5: a stranger's frame of 20,000 items once earned 20,000 error replies.
TEST(VppServerSecurity, BeforeHelloABigFrameEarnsOneErrorAndAClose) {
    auto o = server_options();
    o.max_message_bytes = 1 << 20;
    VppServer server(o);
    server.start();
    std::string frame = "[";
    for (int i = 0; i < 20000; ++i) frame += i ? ",{}" : "{}";
    frame += "]";
    WsClient ws;
    ws.connect("127.0.0.1", server.port(), "/ws/device", kTimeout);
    ws.send(frame, kTimeout);
    const auto reply = ws.receive(kTimeout);
    ASSERT_TRUE(reply.has_value());
    EXPECT_LT(reply->size(), 500u) << "one error, not one per item";
    bool closed = false;
    try {
        closed = !ws.receive(kTimeout).has_value();
    } catch (const core::IoError&) {
        closed = true;
    }
    EXPECT_TRUE(closed);
    EXPECT_TRUE(served(server.port(), 2));
}

// D12: bytes that came with the upgrade request once were dropped.
TEST(VppServerSecurity, AFrameSentWithTheUpgradeRequestIsRead) {
    VppServer server(server_options());
    server.start();
    const std::string hello = encode_device_frame({testing::battery_hello(3)}, false);
    // A client-to-server frame: FIN + text, masked, 16-bit length when needed.
    std::string ws_frame = "\x81";
    const unsigned char mask[4] = {0x11, 0x22, 0x33, 0x44};
    if (hello.size() < 126) {
        ws_frame += static_cast<char>(0x80 | hello.size());
    } else {
        ws_frame += static_cast<char>(0x80 | 126);
        ws_frame += static_cast<char>(hello.size() >> 8);
        ws_frame += static_cast<char>(hello.size() & 0xff);
    }
    ws_frame.append(reinterpret_cast<const char*>(mask), 4);
    for (std::size_t i = 0; i < hello.size(); ++i)
        ws_frame += static_cast<char>(hello[i] ^ mask[i % 4]);
    RawSocket raw(server.port());
    raw.send_all(
        "GET /ws/device HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
        "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
        "Sec-WebSocket-Version: 13\r\n\r\n" +
        ws_frame);
    const std::string got = raw.read_until("welcome");
    EXPECT_EQ(got.rfind("HTTP/1.1 101", 0), 0u) << got;
    EXPECT_NE(got.find("welcome"), std::string::npos) << got;
}

// The opening of a masked client-to-server text frame that announces `payload` bytes
// (126 or more: the 16-bit length), with its mask.
std::string masked_frame_head(std::size_t payload) {
    std::string head = "\x81";
    head += static_cast<char>(0x80 | 126);
    head += static_cast<char>(payload >> 8);
    head += static_cast<char>(payload & 0xff);
    head += std::string("\x11\x22\x33\x44", 4);
    return head;
}

const std::string kDeviceUpgrade =
    "GET /ws/device HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
    "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
    "Sec-WebSocket-Version: 13\r\n\r\n";

std::int64_t server_counter(VppServer& server, const std::string& name) {
    return nlohmann::json::parse(server.state_json())["server"][name].get<std::int64_t>();
}

// Probe 11: a stranger trickling a byte every 10 s into an unfinished hello once held its
// connection past 75 s (Beast's idle timeout restarts at every byte). The hello must be
// whole within the I/O timeout, here 1 s, however its bytes come: a byte every 100 ms (ten
// per timeout, so an idle timeout alone never fires) into a frame of 300 bytes, which would
// take 30 s to complete, is cut off long before.
TEST(VppServerSecurity, AHelloTrickledByteByByteIsCutOffAtTheTimeout) {
    auto o = server_options();
    o.io_timeout_s = 1.0;
    VppServer server(o);
    server.start();
    RawSocket raw(server.port());
    raw.send_all(kDeviceUpgrade + masked_frame_head(300));
    EXPECT_EQ(raw.read_until("\r\n\r\n").rfind("HTTP/1.1 101", 0), 0u);
    bool cut_off = false;
    for (int sent = 0; sent < 299 && !cut_off; ++sent) {
        // The attack's own pace, not a wait for the server: each byte goes 100 ms after the
        // last, as the probe's went 10 s apart against a 30 s timeout.
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        cut_off = !raw.send_byte('x') || raw.closed_by_peer();
    }
    EXPECT_TRUE(cut_off) << "the unfinished hello was still open after 299 bytes";
    EXPECT_GE(server_counter(server, "timeouts"), 1);
    EXPECT_TRUE(served(server.port(), 6));
}

// Probe 14: after hello, a frame of 20,000 "{}" items once drew 22.7 times its bytes in
// errors (one per item), and items that are not objects were not charged to the link's
// rate. A run of alike errors is one error, a frame's errors are bounded by its size, and
// every item counts against the rate.
TEST(VppServerSecurity, AFrameOfBadItemsAfterHelloDrawsRepliesBoundedByItsSize) {
    auto o = server_options();
    o.max_messages_per_s = 10000.0;
    VppServer server(o);
    server.start();
    DeviceClient dev(server.port());
    ASSERT_TRUE(std::holds_alternative<Welcome>(dev.ask({testing::battery_hello(7)}).front()));
    const auto batch_of = [](const std::string& item, int n) {
        std::string frame = R"({"v":1,"type":"batch","items":[)";
        for (int i = 0; i < n; ++i) {
            if (i > 0) frame += ',';
            frame += item;
        }
        return frame + "]}";
    };
    const std::string empties = batch_of("{}", 5000);
    dev.ws.send(empties, kTimeout);
    const auto reply = dev.ws.receive(kTimeout);
    ASSERT_TRUE(reply.has_value());
    // The bound the server keeps: twice the frame's bytes and 1 KiB of errors, and one more
    // error that says how many were left out.
    EXPECT_LE(reply->size(), 2 * empties.size() + 2048) << reply->substr(0, 300);
    std::vector<ServerMessage> m;
    std::string why;
    ASSERT_TRUE(parse_server_frame(*reply, m, &why)) << why;
    EXPECT_EQ(m.size(), 1u) << "one error for the run";
    // Items with a device number are not alike: bounded by bytes instead.
    std::string numbered = R"({"v":1,"type":"batch","items":[)";
    for (int i = 0; i < 3000; ++i) {
        if (i > 0) numbered += ',';
        numbered += fmt::format(R"({{"device":{}}})", i);
    }
    numbered += "]}";
    dev.ws.send(numbered, kTimeout);
    const auto bounded = dev.ws.receive(kTimeout);
    ASSERT_TRUE(bounded.has_value());
    EXPECT_LE(bounded->size(), 2 * numbered.size() + 2048);
    EXPECT_NE(bounded->find("left out"), std::string::npos);
    // 20,000 items with no '{' among them are 20,000 messages, over the 10,000 a second.
    const auto r = dev.ask_raw(batch_of("1", 20000));
    EXPECT_EQ(error_of(r), ErrorCode::kRateLimited);
    EXPECT_TRUE(served(server.port(), 8));
}

// D13: fail closed. With no operator or grid credential configured, nobody controls.
TEST(VppServerSecurity, WithoutPrincipalsNobodyMayControl) {
    VppServerOptions o = server_options();
    o.credentials = Credentials();  // no devices, no principals
    VppServer server(o);
    server.start();
    for (const std::string token : {"", "op", "anything"}) {
        HttpRequest r;
        r.port = server.port();
        r.method = "POST";
        r.target = "/api/reference";
        r.body = R"({"vpp":"pem","p_ref_mw":5})";
        r.bearer_token = token;
        EXPECT_EQ(http_request(r).status, 401) << token;
    }
    EXPECT_EQ(nlohmann::json::parse(server.state_json())["vpp"]["pem"]["p_ref_mw"], 0.0);
}

// An unauthenticated /ws/grid client can neither read the VPP's state nor steer it.
TEST(VppServerSecurity, AnUnauthenticatedGridClientCanNeitherReadNorSteer) {
    auto o = server_options();
    o.speed = 100.0;  // a state every 20 ms for those who may see it
    VppServer server(o);
    server.start();
    DeviceClient dev(server.port());
    dev.ask({testing::battery_hello(4)});
    for (const std::string& token :
         std::vector<std::string>{"", "op", "view", testing::device_token(4)}) {
        WsClient grid;
        grid.connect("127.0.0.1", server.port(), "/ws/grid", kTimeout);
        GridMessage ref;
        ref.type = GridMessage::Type::kReference;
        ref.vpp = "pem";
        ref.p_ref_mw = 7.0;
        grid.send(encode_grid_message(ref), kTimeout);  // before any hello
        GridServerMessage m;
        std::string why;
        ASSERT_TRUE(parse_grid_server_message(*grid.receive(kTimeout), &m, &why)) << why;
        EXPECT_EQ(m.type, GridServerMessage::Type::kError);
        WsClient again;
        again.connect("127.0.0.1", server.port(), "/ws/grid", kTimeout);
        GridMessage hello;
        hello.token = token;
        again.send(encode_grid_message(hello), kTimeout);
        ASSERT_TRUE(parse_grid_server_message(*again.receive(kTimeout), &m, &why)) << why;
        EXPECT_EQ(m.type, GridServerMessage::Type::kError) << token;
        // Then the server lets it go: no state ever reaches it.
        bool closed = false;
        try {
            closed = !again.receive(1.0).has_value();
        } catch (const core::IoError&) {
            closed = true;
        }
        EXPECT_TRUE(closed) << token;
    }
    EXPECT_EQ(nlohmann::json::parse(server.state_json())["vpp"]["pem"]["p_ref_mw"], 0.0);
    // The grid credential is welcome.
    WsClient grid;
    grid.connect("127.0.0.1", server.port(), "/ws/grid", kTimeout);
    GridMessage hello;
    hello.token = "grid";
    grid.send(encode_grid_message(hello), kTimeout);
    GridServerMessage m;
    std::string why;
    ASSERT_TRUE(parse_grid_server_message(*grid.receive(kTimeout), &m, &why)) << why;
    EXPECT_EQ(m.type, GridServerMessage::Type::kWelcome);
}

// A device revoked in the credential file while connected is refused at its next message
// (the server rereads the file within a second) and its connection closed.
TEST(VppServerSecurity, ARevokedDeviceIsCutOff) {
    const auto dir = packetgrid::testing::temp_dir("pg-revoke");
    std::filesystem::create_directories(dir);
    CredentialStore store(dir / "credentials.db");
    const auto tokens = store.add_devices("pem", 0, 1);
    VppServerOptions o = server_options();
    o.credentials = Credentials();
    o.credential_file = dir / "credentials.db";
    VppServer server(o);
    server.start();
    DeviceClient dev(server.port());
    ASSERT_TRUE(std::holds_alternative<Welcome>(
        dev.ask({Hello{0, DeviceKind::kBattery, 5.0, 0.0, "", tokens[0].second}}).front()));
    DeviceClient other(server.port());
    // Device 0's token is not device 1's.
    EXPECT_EQ(error_of(other.ask({Hello{1, DeviceKind::kBattery, 5.0, 0.0, "", tokens[0].second}})),
              ErrorCode::kUnauthorized);
    // Both devices revoked in one statement. The server counts no rereads of the file, so
    // device 1 tells when it has this one: its hello, with its own credential, is refused as
    // revoked from then on (and welcomed before).
    EXPECT_EQ(store.revoke_devices("pem", 0, 1), 2);
    ASSERT_TRUE(packetgrid::testing::eventually([&] {
        DeviceClient probe(server.port());
        const auto r = probe.ask_raw(encode_device_frame(
            {Hello{1, DeviceKind::kBattery, 5.0, 0.0, "", tokens[1].second}}, false));
        const auto* e = r.empty() ? nullptr : std::get_if<ProtocolError>(&r.front());
        return e != nullptr && e->code == ErrorCode::kRevoked;
    }));
    const auto revoked_closes = [&] {
        return nlohmann::json::parse(server.state_json())["server"]["revoked_closes"].get<int>();
    };
    const int closes_before = revoked_closes();  // the probe's
    EXPECT_EQ(error_of(dev.ask({Request{0, 1, PacketMode::kCharge, 0.5}})), ErrorCode::kRevoked);
    bool closed = false;
    try {
        closed = !dev.ws.receive(kTimeout).has_value();
    } catch (const core::IoError&) {
        closed = true;
    }
    EXPECT_TRUE(closed);
    EXPECT_EQ(revoked_closes(), closes_before + 1);
    std::filesystem::remove_all(dir);
}

// The server's counters as its live stream carries them, frame by frame: while it is out of
// descriptors it accepts no new connection, so an /api/state request would wait.
class ServerCounters {
  public:
    explicit ServerCounters(std::uint16_t port) {
        ui_.set_handshake_headers({{"Authorization", "Bearer view"}});
        ui_.connect("127.0.0.1", port, "/ws/ui", kTimeout);
    }
    /// `name` of the next frame's server counters; -1 if the stream ends.
    std::int64_t next(const std::string& name) {
        while (const auto text = ui_.receive(kTimeout)) {
            const auto j = nlohmann::json::parse(*text, nullptr, false);
            if (j.is_object() && j["type"] == "ui") return j["server"][name].get<std::int64_t>();
        }
        return -1;
    }

  private:
    WsClient ui_;
};

// D10: out of file descriptors, the accept loop once spun at 100 % CPU. A server limited to
// 64 descriptors is flooded past its limit: it backs off (an accept retried every 100 ms,
// each failure counted in accept_errors) and serves again once the connections go. What the
// back-off costs in CPU is measured by bench/accept_backoff.sh, not by a test.
TEST(VppServerSecurity, OutOfDescriptorsTheServerBacksOffAndRecovers) {
    namespace pt = packetgrid::testing;
    const auto dir = pt::temp_dir("pg-fd-limit");
    std::filesystem::create_directories(dir);
    pt::ChildProcess server(
        {"/bin/sh", "-c",
         "ulimit -n 64 && exec " + pt::cli() + " vpp-server --open-devices --port 0"},
        dir / "server.log", {"PACKETGRID_VIEWER_TOKEN=view"});
    const std::uint16_t port = server.await_listening_port();
    ASSERT_GT(port, 0) << server.log();
    ServerCounters counters(port);
    const auto flood_start = std::chrono::steady_clock::now();
    {
        std::vector<std::unique_ptr<RawSocket>> flood;
        for (int i = 0; i < 100; ++i) flood.push_back(std::make_unique<RawSocket>(port));
        // Held until the server has met its limit and backed off a few times.
        ASSERT_TRUE(pt::eventually([&] { return counters.next("accept_errors") >= 5; }));
    }
    // The flood's sockets close; the server reads their ends, and has descriptors again.
    ASSERT_TRUE(pt::eventually([&] {
        try {
            return served(port, 5);
        } catch (const core::IoError&) {  // not accepted before the handshake's deadline
            return false;
        }
    }));
    HttpRequest r;
    r.port = port;
    r.bearer_token = "view";
    const auto errors =
        nlohmann::json::parse(http_request(r).body)["server"]["accept_errors"].get<double>();
    const double since_flood_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - flood_start).count();
    // At most one retry per 100 ms since the flood began, however busy the machine (a busy
    // one retries less often, never more); a loop spinning on the error counts thousands.
    EXPECT_LE(errors, since_flood_s / 0.1 + 1.0);
    server.signal(SIGTERM);
    EXPECT_EQ(server.await_exit(), 0) << server.log();
    std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace packetgrid::net
