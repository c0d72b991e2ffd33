// SPDX-License-Identifier: MIT
// The server over TLS with a CA made at test time by the openssl command: a wss device and
// an https operator get through with the CA, and fail without it, against a certificate
// for another name, or in plaintext.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "net_test_support.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/vpp_server.hpp"
#include "test_ca.hpp"

namespace packetgrid::net {
namespace {

using testing::kTimeout;

struct TlsServer {
    testing::TestCa ca{packetgrid::testing::temp_dir("pg-tls-ca")};
    std::unique_ptr<VppServer> server;

    explicit TlsServer(const std::string& san = "IP:127.0.0.1") {
        const auto issued = ca.issue("server", san);
        VppServerOptions o;
        o.port = 0;
        o.vpps.front().coordinator.rule = pem::CoordinatorRule::kGrantAll;
        o.credentials = testing::test_credentials();
        o.tls_cert = issued.cert;
        o.tls_key = issued.key;
        server = std::make_unique<VppServer>(o);
        server->start();
    }
    ~TlsServer() {
        server.reset();
        std::filesystem::remove_all(ca.dir);
    }
    Endpoint endpoint(bool with_ca) const {
        Endpoint e;
        e.port = server->port();
        e.tls = true;
        if (with_ca) e.ca_file = ca.cert;
        return e;
    }
    HttpRequest state_request(bool with_ca) const {
        HttpRequest r;
        r.port = server->port();
        r.tls = true;
        if (with_ca) r.ca_file = ca.cert;
        r.bearer_token = "view";
        return r;
    }
};

TEST(VppServerTls, AWssDeviceAndAnHttpsOperatorGetThroughWithTheCa) {
    TlsServer s;
    testing::DeviceClient device(s.endpoint(true));
    ASSERT_TRUE(std::holds_alternative<Welcome>(device.ask({testing::battery_hello(1)}).front()));
    const auto g = device.ask({Request{1, 1, PacketMode::kCharge, 0.5}});
    EXPECT_TRUE(std::holds_alternative<Grant>(g.front()));
    const HttpResponse res = http_request(s.state_request(true));
    ASSERT_EQ(res.status, 200) << res.body;
    const auto j = nlohmann::json::parse(res.body);
    EXPECT_TRUE(j["tls"].get<bool>());
    EXPECT_EQ(j["vpp"]["pem"]["counters"]["grants"], 1);
}

TEST(VppServerTls, WithoutTheCaTheServerIsNotTrusted) {
    TlsServer s;
    WsClient ws;
    EXPECT_THROW(ws.connect(s.endpoint(false), "/ws/device", kTimeout), core::IoError);
    EXPECT_THROW(http_request(s.state_request(false)), core::IoError);
    EXPECT_GE(nlohmann::json::parse(s.server->state_json())["server"]["tls_failures"], 1);
}

TEST(VppServerTls, ACertificateForAnotherNameIsRefused) {
    TlsServer s("DNS:other.example");  // the client asks for 127.0.0.1
    WsClient ws;
    try {
        ws.connect(s.endpoint(true), "/ws/device", kTimeout);
        ADD_FAILURE() << "a certificate for other.example was accepted for 127.0.0.1";
    } catch (const core::IoError& e) {
        EXPECT_NE(std::string(e.what()).find("certificate"), std::string::npos) << e.what();
    }
    EXPECT_THROW(http_request(s.state_request(true)), core::IoError);
}

TEST(VppServerTls, PlaintextToTheTlsPortFails) {
    TlsServer s;
    WsClient ws;
    EXPECT_THROW(ws.connect("127.0.0.1", s.server->port(), "/ws/device", kTimeout), core::IoError);
    HttpRequest plain = s.state_request(true);
    plain.tls = false;
    plain.timeout_s = 2.0;
    EXPECT_THROW(http_request(plain), core::IoError);
    // And the server still serves TLS clients.
    testing::DeviceClient device(s.endpoint(true));
    EXPECT_TRUE(std::holds_alternative<Welcome>(device.ask({testing::battery_hello(2)}).front()));
}

// `openssl s_client` speaking TLS 1.2 with one suite only, to the server's port: its exit
// status and what it printed.
std::pair<int, std::string> tls12_handshake(const TlsServer& s, const std::string& cipher) {
    int status = -1;
    // `timeout` bounds a hang only: a handshake to the loopback takes milliseconds.
    const std::string log = packetgrid::testing::run_capture(
        "timeout 120 openssl s_client -connect 127.0.0.1:" + std::to_string(s.server->port()) +
            " -tls1_2 -cipher " + cipher + " -CAfile " + s.ca.cert.string() + " </dev/null",
        &status);
    return {status, log};
}

// The hostile probe found TLS 1.2 still offering the CBC suites with SHA-1 MACs: a client
// that offers only such a suite is now refused, while an AEAD suite with ECDHE gets through.
TEST(VppServerTls, ATls12ClientOfferingOnlyACbcSha1SuiteIsRefused) {
    TlsServer s;
    const auto [cbc_status, cbc_log] = tls12_handshake(s, "ECDHE-ECDSA-AES128-SHA");
    EXPECT_NE(cbc_status, 0) << cbc_log;
    EXPECT_EQ(cbc_log.find("Cipher is ECDHE-ECDSA-AES128-SHA"), std::string::npos) << cbc_log;
    const auto [gcm_status, gcm_log] = tls12_handshake(s, "ECDHE-ECDSA-AES128-GCM-SHA256");
    EXPECT_EQ(gcm_status, 0) << gcm_log;
    EXPECT_NE(gcm_log.find("Cipher is ECDHE-ECDSA-AES128-GCM-SHA256"), std::string::npos)
        << gcm_log;
}

TEST(VppServerTls, RefusesAKeyThatIsNotThereOrOnlyHalfAPair) {
    VppServerOptions o;
    o.port = 0;
    o.tls_cert = "/nonexistent/cert.pem";
    o.tls_key = "/nonexistent/key.pem";
    EXPECT_THROW(VppServer{o}, core::Error);
    o.tls_key.clear();
    EXPECT_THROW(VppServer{o}, core::ConfigError);
}

}  // namespace
}  // namespace packetgrid::net
