// SPDX-License-Identifier: MIT
// Every client of ours reaches a server by its host name, with the server's certificate
// checked against that name: a server whose certificate names localhost alone (no IP
// address in it) serves wss://localhost and https://localhost to the device client and the
// operator's requests, the emulator, the bridge, the grid process's link and the load
// generator; a certificate that names another host is refused by each.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "net_test_support.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/bridge.hpp"
#include "packetgrid/net/credentials.hpp"
#include "packetgrid/net/grid_link.hpp"
#include "packetgrid/net/vpp_server.hpp"
#include "polling.hpp"
#include "test_ca.hpp"
#include "test_support.hpp"

namespace packetgrid::net {
namespace {

namespace fs = std::filesystem;
using testing::kTimeout;

// A server on loopback whose certificate names `san` (a DNS name only), every device of
// fleet-tracking's fleet and the test principals with their own credentials.
struct NamedServer {
    fs::path dir = packetgrid::testing::temp_dir("pg-host-names");
    testing::TestCa ca{dir / "ca"};
    fs::path db = dir / "credentials.db", tokens = dir / "device.tokens";
    std::unique_ptr<VppServer> server;

    explicit NamedServer(const std::string& san) {
        const auto issued = ca.issue("server", san);
        {
            CredentialStore store(db);
            write_token_file(tokens, store.add_devices("pem", 0, 2099));
        }
        VppServerOptions o;
        o.port = 0;
        o.tls_cert = issued.cert;
        o.tls_key = issued.key;
        o.credential_file = db;
        o.credentials = testing::test_credentials(0);  // the principals op, view, grid
        o.vpps.front().coordinator.rule = pem::CoordinatorRule::kGrantAll;
        o.vpps.front().max_messages_per_device_s = 1e9;
        o.speed = 1000.0;  // periods of 2 ms: an emulator's requests decided at once
        server = std::make_unique<VppServer>(o);
        server->start();
    }
    ~NamedServer() {
        server.reset();
        fs::remove_all(dir);
    }
    Endpoint at(const std::string& host) const {
        Endpoint e;
        e.host = host;
        e.port = server->port();
        e.tls = true;
        e.ca_file = ca.cert;
        return e;
    }
    std::string url(const char* scheme = "wss") const {
        return std::string(scheme) + "://localhost:" + std::to_string(server->port());
    }
};

// A command's exit status, with its standard output and error in `out`.
int run(const std::string& command, std::string* out) {
    FILE* p = popen((command + " 2>&1").c_str(), "r");
    char buf[4096];
    out->clear();
    while (p && fgets(buf, sizeof buf, p)) *out += buf;
    const int status = p ? pclose(p) : -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string emulate(const NamedServer& s, int steps) {
    return packetgrid::testing::cli() + " emulate " +
           packetgrid::testing::scenario("fleet-tracking.toml") + " --server " + s.url() +
           " --tls-ca " + s.ca.cert.string() + " --tokens " + s.tokens.string() +
           " --unpaced -q --connections 2 --steps " + std::to_string(steps) +
           " --set vpp[0].burn_in_h=0.1 --set vpp[0].devices[0].count=200"
           " --set vpp[0].devices[1].count=20";
}

std::string load_generator(const NamedServer& s) {
    const fs::path vpp_load = fs::path(packetgrid::testing::cli()).parent_path() / "vpp_load";
    EXPECT_TRUE(fs::exists(vpp_load)) << vpp_load << " (bench/) is built with the tests";
    return vpp_load.string() + " --host localhost --port " + std::to_string(s.server->port()) +
           " --tls-ca " + s.ca.cert.string() + " --tokens " + s.tokens.string() +
           // Its connections get a 2 s head start, its clock then runs 3 s: a margin a busy
           // machine's TLS handshakes of two connections do not use up.
           " --mode per-device --connections 2 --rate 0 --seconds 3";
}

GridLinkOptions grid_link_to(const Endpoint& e) {
    GridLinkOptions o;
    o.server = e;
    o.token = "grid";
    o.timeout_s = kTimeout;
    return o;
}

TEST(HostNames, TheDeviceClientAndTheOperatorReachLocalhostByName) {
    NamedServer s("DNS:localhost");
    testing::DeviceClient device(s.at("localhost"));
    const std::string token = read_token_file(s.tokens).at(1);
    const auto reply = device.ask({Hello{1, DeviceKind::kBattery, 5.0, 0.0, "", token}});
    ASSERT_EQ(reply.size(), 1u);
    EXPECT_TRUE(std::holds_alternative<Welcome>(reply.front()));
    HttpRequest r;
    r.host = "localhost";
    r.port = s.server->port();
    r.tls = true;
    r.ca_file = s.ca.cert;
    r.bearer_token = "view";
    const HttpResponse res = http_request(r);
    EXPECT_EQ(res.status, 200) << res.body;
    // The certificate names localhost only: the address it resolves to is not in it.
    WsClient by_address;
    EXPECT_THROW(by_address.connect(s.at("127.0.0.1"), "/ws/device", kTimeout), core::IoError);
}

TEST(HostNames, TheEmulatorTheGridLinkTheBridgeAndTheLoadGeneratorConnectByName) {
    NamedServer s("DNS:localhost");
    std::string out;
    ASSERT_EQ(run(emulate(s, 20), &out), 0) << out;
    const auto report = nlohmann::json::parse(out.substr(out.rfind("{\"steps\"")));
    EXPECT_EQ(report["errors"], 0) << out;
    EXPECT_GT(report["grants"].get<int>(), 0) << out;

    GridLink direct(grid_link_to(s.at("localhost")));  // the grid process's own link
    EXPECT_EQ(direct.vpps(), std::vector<std::string>{"pem"});

    BridgeOptions b;
    b.listen_port = 0;
    b.server = s.at("localhost");
    std::atomic<bool> stop{false};
    static std::atomic<std::uint16_t> bridge_port{0};
    bridge_port = 0;
    std::thread bridge(
        [&] { run_bridge(b, stop, [](std::uint16_t port) { bridge_port = port; }); });
    ASSERT_TRUE(packetgrid::testing::eventually([] { return bridge_port != 0; }));
    Endpoint plain;
    plain.port = bridge_port;  // the grid process speaks plaintext to the bridge beside it
    {
        GridLink through_bridge(grid_link_to(plain));
        EXPECT_EQ(through_bridge.vpps(), std::vector<std::string>{"pem"});
    }
    stop = true;
    bridge.join();

    ASSERT_EQ(run(load_generator(s), &out), 0) << out;
    const auto load = nlohmann::json::parse(out.substr(out.rfind("{\"mode\"")));
    EXPECT_GT(load["decided"].get<int>(), 0) << out;
    EXPECT_EQ(load["failed_connections"], 0) << out;
}

TEST(HostNames, ACertificateNamingAnotherHostIsRefusedByEveryClient) {
    NamedServer s("DNS:other.example");
    WsClient ws;
    try {
        ws.connect(s.at("localhost"), "/ws/device", kTimeout);
        ADD_FAILURE() << "a certificate for other.example was accepted for localhost";
    } catch (const core::IoError& e) {
        EXPECT_NE(std::string(e.what()).find("certificate"), std::string::npos) << e.what();
    }
    EXPECT_THROW(GridLink{grid_link_to(s.at("localhost"))}, core::IoError);
    std::string out;
    EXPECT_NE(run(emulate(s, 2), &out), 0) << out;
    EXPECT_NE(out.find("certificate"), std::string::npos) << out;
    EXPECT_NE(run(load_generator(s), &out), 0) << out;
    // Not one device got through.
    const auto st = nlohmann::json::parse(s.server->state_json());
    EXPECT_EQ(st["vpp"]["pem"]["counters"]["hellos"], 0);
    EXPECT_GE(st["server"]["tls_failures"].get<int>(), 1);
}

}  // namespace
}  // namespace packetgrid::net
