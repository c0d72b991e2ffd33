// SPDX-License-Identifier: MIT
// The server against the hostile inputs of a security review, over real sockets: each one
// that once crashed, froze, steered or bloated the server, as a regression test.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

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
        timeval tv{5, 0};
        setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    }
    ~RawSocket() { close(fd_); }
    void send_all(const std::string& bytes) {
        EXPECT_EQ(::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL),
                  static_cast<ssize_t>(bytes.size()));
    }
    // Everything until the server closes or `until` appears (or 5 s pass).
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
    EXPECT_EQ(store.revoke_devices("pem", 0, 0), 1);
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    EXPECT_EQ(error_of(dev.ask({Request{0, 1, PacketMode::kCharge, 0.5}})), ErrorCode::kRevoked);
    bool closed = false;
    try {
        closed = !dev.ws.receive(kTimeout).has_value();
    } catch (const core::IoError&) {
        closed = true;
    }
    EXPECT_TRUE(closed);
    EXPECT_EQ(nlohmann::json::parse(server.state_json())["server"]["revoked_closes"], 1);
    std::filesystem::remove_all(dir);
}

// D10: out of file descriptors, the accept loop once spun at 100 % CPU. A server limited to
// 64 descriptors is held at its limit for 3 s: it backs off (well under a second of CPU)
// and serves again once the connections go.
TEST(VppServerSecurity, OutOfDescriptorsTheServerBacksOffAndRecovers) {
    const std::uint16_t port = static_cast<std::uint16_t>(30000 + getpid() % 20000);
    const pid_t server = fork();
    if (server == 0) {
        const std::string cmd = "ulimit -n 64 && exec " + packetgrid::testing::cli() +
                                " vpp-server --open-devices --port " + std::to_string(port) +
                                " >/dev/null 2>&1";
        execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
        _exit(127);
    }
    auto cpu_s = [&] {
        std::ifstream stat("/proc/" + std::to_string(server) + "/stat");
        std::string text((std::istreambuf_iterator<char>(stat)), {});
        std::istringstream fields(text.substr(text.rfind(')') + 2));
        std::string f;
        long ticks = 0;
        for (int i = 3; i <= 15 && fields >> f; ++i)
            if (i == 14 || i == 15) ticks += std::stol(f);
        return static_cast<double>(ticks) / static_cast<double>(sysconf(_SC_CLK_TCK));
    };
    bool up = false;
    for (int i = 0; i < 100 && !up; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        HttpRequest r;
        r.port = port;
        r.target = "/healthz";
        try {
            up = http_request(r).status == 200;
        } catch (const core::IoError&) {
        }
    }
    ASSERT_TRUE(up);
    {
        std::vector<std::unique_ptr<RawSocket>> flood;
        for (int i = 0; i < 100; ++i) flood.push_back(std::make_unique<RawSocket>(port));
        const double before = cpu_s();
        std::this_thread::sleep_for(std::chrono::seconds(3));
        EXPECT_LT(cpu_s() - before, 1.0) << "the accept loop spins";
    }
    std::this_thread::sleep_for(std::chrono::seconds(1));
    EXPECT_TRUE(served(port, 5));
    kill(server, SIGTERM);
    int status = 0;
    waitpid(server, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
}

}  // namespace
}  // namespace packetgrid::net
