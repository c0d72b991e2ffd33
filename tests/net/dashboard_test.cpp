// SPDX-License-Identifier: MIT
// The operator's dashboard as the server serves it (docs/dashboard.md): the page and the
// plotting library come from the binary itself, byte for byte the files of web/, with a
// Content-Security-Policy that keeps the page to this server; --web-root serves a folder's
// own files instead; no other path reaches a file.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "net_test_support.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/credentials.hpp"
#include "packetgrid/net/detail/ui_feed.hpp"
#include "packetgrid/net/grid_protocol.hpp"
#include "packetgrid/net/vpp_server.hpp"
#include "packetgrid/net/ws_client.hpp"
#include "packetgrid/sim/operator_command.hpp"
#include "polling.hpp"
#include "test_support.hpp"

namespace packetgrid::net {
namespace {

namespace fs = std::filesystem;

using testing::kTimeout;

const fs::path kWeb = fs::path(PACKETGRID_SOURCE_DIR) / "web";

HttpResponse get(std::uint16_t port, const std::string& target) {
    HttpRequest r;
    r.port = port;
    r.method = "GET";
    r.target = target;
    return http_request(r);
}

VppServerOptions options() {
    VppServerOptions o;
    o.port = 0;
    o.credentials = testing::test_credentials();
    return o;
}

TEST(Dashboard, ThePageAndItsLibraryAreServedFromTheBinaryWithAPolicyThatKeepsThemLocal) {
    VppServer server(options());
    server.start();
    const HttpResponse page = get(server.port(), "/");
    ASSERT_EQ(page.status, 200);
    EXPECT_EQ(page.header("Content-Type"), "text/html; charset=utf-8");
    EXPECT_TRUE(page.body == packetgrid::testing::slurp(kWeb / "index.html"));
    const std::string csp = page.header("Content-Security-Policy");
    EXPECT_NE(csp.find("default-src 'none'"), std::string::npos) << csp;
    EXPECT_NE(csp.find("script-src 'self'"), std::string::npos) << csp;
    EXPECT_NE(csp.find("connect-src 'self'"), std::string::npos) << csp;
    EXPECT_NE(csp.find("frame-ancestors 'none'"), std::string::npos) << csp;
    EXPECT_EQ(page.header("X-Content-Type-Options"), "nosniff");
    // uPlot as npm installed it (web/package-lock.json pins it).
    const HttpResponse lib = get(server.port(), "/assets/uPlot.iife.min.js");
    ASSERT_EQ(lib.status, 200);
    EXPECT_EQ(lib.header("Content-Type"), "text/javascript; charset=utf-8");
    EXPECT_TRUE(lib.body == packetgrid::testing::slurp(kWeb / "node_modules" / "uplot" / "dist" /
                                                       "uPlot.iife.min.js"));
    EXPECT_EQ(get(server.port(), "/assets/dashboard.css").header("Content-Type"),
              "text/css; charset=utf-8");
    EXPECT_EQ(get(server.port(), "/?from=bookmark").status, 200);
    // The page needs no credential; what it shows does.
    EXPECT_EQ(get(server.port(), "/api/state").status, 401);
    // Only the embedded names are files; anything else is no route.
    for (const std::string target :
         {"/assets/", "/assets/../CMakeLists.txt", "/assets/package.json", "/index.html",
          "/assets/%2e%2e/CMakeLists.txt", "/assets/dashboard.js/x"})
        EXPECT_EQ(get(server.port(), target).status, 404) << target;
}

TEST(Dashboard, AWebRootServesItsOwnFilesAndLeavesTheRestEmbedded) {
    const fs::path dir = packetgrid::testing::temp_dir("pg-web-root");
    fs::create_directories(dir);
    std::ofstream(dir / "index.html") << "<!doctype html><title>edited</title>";
    std::ofstream(dir / "secret.txt") << "not served";
    VppServerOptions o = options();
    o.web_root = dir;
    VppServer server(o);
    server.start();
    EXPECT_EQ(get(server.port(), "/").body, "<!doctype html><title>edited</title>");
    // Edited while the server runs: the next request reads it.
    std::ofstream(dir / "index.html") << "<!doctype html><title>again</title>";
    EXPECT_EQ(get(server.port(), "/").body, "<!doctype html><title>again</title>");
    EXPECT_TRUE(get(server.port(), "/assets/dashboard.js").body ==
                packetgrid::testing::slurp(kWeb / "dashboard.js"));
    EXPECT_EQ(get(server.port(), "/assets/secret.txt").status, 404);
    fs::remove_all(dir);
}

HttpResponse request(std::uint16_t port,
                     const std::string& method,
                     const std::string& target,
                     const std::string& body,
                     std::vector<std::pair<std::string, std::string>> headers = {}) {
    HttpRequest r;
    r.port = port;
    r.method = method;
    r.target = target;
    r.body = body;
    r.headers = std::move(headers);
    return http_request(r);
}

// The session id from a Set-Cookie header ("pg_session=<id>; Path=/; ...").
std::string session_of(const HttpResponse& r) {
    const std::string c = r.header("Set-Cookie");
    const auto eq = c.find('='), semi = c.find(';');
    return eq == std::string::npos ? "" : c.substr(eq + 1, semi - eq - 1);
}

// What a browser sends with every request of the page: the cookie and, for a POST or a
// WebSocket, the page's origin (http_request's Host is the bare address, a WebSocket
// handshake's has the port: ws_origin).
std::vector<std::pair<std::string, std::string>> browser(
    const std::string& session, const std::string& origin = "http://127.0.0.1") {
    return {{"Cookie", "theme=dark; pg_session=" + session}, {"Origin", origin}};
}

std::string ws_origin(std::uint16_t port) {
    return "http://127.0.0.1:" + std::to_string(port);
}

// The grid link, said hello to with its credential; true once its welcome came.
bool connect_grid(WsClient& grid, std::uint16_t port) {
    grid.connect("127.0.0.1", port, "/ws/grid", kTimeout);
    GridMessage hello;
    hello.token = "grid";
    grid.send(encode_grid_message(hello), kTimeout);
    return grid.receive(kTimeout).has_value();
}

std::string sign_in(std::uint16_t port, const std::string& token) {
    const HttpResponse r =
        request(port, "POST", "/api/session", nlohmann::json{{"token", token}}.dump(),
                {{"Origin", "http://127.0.0.1"}});
    EXPECT_EQ(r.status, 200) << r.body;
    return session_of(r);
}

nlohmann::json next_of_type(WsClient& ws, const std::string& type) {
    for (int i = 0; i < 100; ++i) {
        const auto text = ws.receive(kTimeout);
        if (!text) break;
        auto j = nlohmann::json::parse(*text);
        if (j["type"] == type) return j;
    }
    ADD_FAILURE() << "no " << type << " frame";
    return {};
}

TEST(Dashboard, ATokenIsExchangedForAnHttpOnlySessionThatActsOnlyFromThePagesOrigin) {
    VppServer server(options());
    server.start();
    const std::uint16_t port = server.port();
    const HttpResponse in = request(port, "POST", "/api/session", R"({"token":"op"})");
    ASSERT_EQ(in.status, 200) << in.body;
    EXPECT_EQ(nlohmann::json::parse(in.body)["role"], "operator");
    const std::string cookie = in.header("Set-Cookie");
    // No script of the page can read it, no other site's request carries it.
    EXPECT_NE(cookie.find("HttpOnly"), std::string::npos) << cookie;
    EXPECT_NE(cookie.find("SameSite=Strict"), std::string::npos) << cookie;
    EXPECT_NE(cookie.find("Path=/"), std::string::npos) << cookie;
    const std::string id = session_of(in);
    EXPECT_EQ(id.size(), 32u);  // 128 random bits
    EXPECT_EQ(cookie.find("op"), std::string::npos) << "the token is not in the cookie";
    EXPECT_EQ(request(port, "GET", "/api/session", "", browser(id)).status, 200);
    EXPECT_EQ(request(port, "GET", "/api/state", "", browser(id)).status, 200);
    const std::string ref = R"({"vpp":"pem","p_ref_mw":0.5})";
    EXPECT_EQ(request(port, "POST", "/api/reference", ref, browser(id)).status, 200);
    // The cookie alone, or from another origin, controls nothing.
    EXPECT_EQ(request(port, "POST", "/api/reference", ref, {{"Cookie", "pg_session=" + id}}).status,
              403);
    EXPECT_EQ(
        request(port, "POST", "/api/reference", ref, browser(id, "http://evil.example")).status,
        403);
    // Signed out, the session is gone.
    EXPECT_EQ(request(port, "DELETE", "/api/session", "", browser(id)).status, 200);
    EXPECT_EQ(request(port, "GET", "/api/session", "", browser(id)).status, 401);
    EXPECT_EQ(request(port, "GET", "/api/state", "", browser(id)).status, 401);
}

TEST(Dashboard, SignInRefusesUnknownGridAndMalformedTokensWithAReason) {
    VppServer server(options());
    server.start();
    for (const auto& [body, status] : std::vector<std::pair<std::string, int>>{
             {R"({"token":"nope"})", 401},
             {R"({"token":"grid"})", 401},  // the grid link's credential is not a person's
             {R"({"token":7})", 400},
             {R"(not json)", 400},
             {R"({"token":")" + std::string(300, 'x') + R"("})", 400}}) {
        const HttpResponse r = request(server.port(), "POST", "/api/session", body);
        EXPECT_EQ(r.status, status) << body;
        EXPECT_TRUE(r.header("Set-Cookie").empty()) << body;
        EXPECT_TRUE(nlohmann::json::parse(r.body).contains("error")) << r.body;
    }
    const HttpResponse viewer =
        request(server.port(), "POST", "/api/session", R"({"token":"view"})");
    ASSERT_EQ(viewer.status, 200);
    const HttpResponse refused = request(server.port(), "POST", "/api/reference",
                                         R"({"p_ref_mw":1})", browser(session_of(viewer)));
    EXPECT_EQ(refused.status, 403);
    EXPECT_NE(refused.body.find("viewer"), std::string::npos) << refused.body;
}

TEST(Dashboard, TheLiveStreamNeedsASessionFromThePagesOriginAndStreamsAtTenHertz) {
    VppServer server(options());
    server.start();
    const std::uint16_t port = server.port();
    WsClient anonymous;
    EXPECT_THROW(anonymous.connect("127.0.0.1", port, "/ws/ui", kTimeout), core::IoError);
    const std::string id = sign_in(port, "op");
    WsClient elsewhere;
    elsewhere.set_handshake_headers(browser(id, "http://evil.example"));
    EXPECT_THROW(elsewhere.connect("127.0.0.1", port, "/ws/ui", kTimeout), core::IoError);

    WsClient ui;
    ui.set_handshake_headers(browser(id, ws_origin(port)));
    ui.connect("127.0.0.1", port, "/ws/ui", kTimeout);
    EXPECT_EQ(next_of_type(ui, "ui_hello")["role"], "operator");
    // Frames paced by the server's 100 ms timer: each one's time (the server's clock, at
    // speed 1) at least 0.1 s after the last, so never more than ten a second. How close
    // to ten a second it keeps on a busy machine is the dashboard benchmark's to measure
    // (bench/ui_stream_rate.cpp), not a test's.
    nlohmann::json frame = next_of_type(ui, "ui");
    for (int i = 0; i < 10; ++i) {
        const double last_s = frame["t_s"].get<double>();
        frame = next_of_type(ui, "ui");
        EXPECT_GE(frame["t_s"].get<double>() - last_s, 0.1 - 1e-9) << "frame " << i;
    }
    EXPECT_TRUE(frame["vpp"].contains("pem"));
    EXPECT_TRUE(frame["vpp"]["pem"].contains("devices_online"));
    EXPECT_TRUE(frame["server"].contains("connections_open"));
    EXPECT_EQ(frame["server"]["ui_streams"], 1);
}

TEST(Dashboard, TheStreamCarriesTheGridsSamplesAndEventsBatchedAndStartsWithTheLog) {
    VppServer server(options());
    server.start();
    const std::uint16_t port = server.port();
    WsClient grid;
    ASSERT_TRUE(connect_grid(grid, port));
    const std::string id = sign_in(port, "view");
    WsClient ui;
    ui.set_handshake_headers(browser(id, ws_origin(port)));
    ui.connect("127.0.0.1", port, "/ws/ui", kTimeout);
    EXPECT_EQ(next_of_type(ui, "ui_hello")["role"], "viewer");
    for (int k = 1; k <= 3; ++k)
        grid.send(encode_grid_live(
                      nlohmann::json{{"t_s", 0.05 * k},
                                     {"f_coi_hz", 59.99},
                                     {"events", {{{"t_s", 0.05 * k}, {"kind", "load_step"}}}}}
                          .dump()),
                  kTimeout);
    // A sample without t_s is refused to the grid side, and never reaches the page.
    grid.send(R"({"v":1,"type":"grid_live","sample":{"f_coi_hz":1}})", kTimeout);
    std::vector<double> t;
    int events = 0;
    for (int i = 0; i < 30 && t.size() < 3; ++i) {
        const auto f = next_of_type(ui, "ui");
        for (const auto& s : f["grid"]) {
            t.push_back(s["t_s"].get<double>());
            EXPECT_FALSE(s.contains("events")) << "events travel in the frame's log";
        }
        events += static_cast<int>(f["events"].size());
    }
    EXPECT_EQ(t, (std::vector<double>{0.05, 0.1, 0.15000000000000002}));
    EXPECT_EQ(events, 3);
    // A stream opened later gets the log so far.
    WsClient later;
    later.set_handshake_headers(browser(id, ws_origin(port)));
    later.connect("127.0.0.1", port, "/ws/ui", kTimeout);
    EXPECT_EQ(next_of_type(later, "ui_hello")["events"].size(), 3u);
}

TEST(Dashboard, BadUiMessagesAreRefusedWithAReasonAndAnOversizeOneClosesTheStream) {
    VppServerOptions o = options();
    o.check_command = [](const std::string& text, std::string* why) {  // as vpp-server's
        sim::OperatorCommand c;
        return sim::parse_operator_command(text, &c, why);
    };
    VppServer server(o);
    server.start();
    const std::uint16_t port = server.port();
    const std::string op = sign_in(port, "op"), viewer = sign_in(port, "view");
    WsClient ui;
    ui.set_handshake_headers(browser(op, ws_origin(port)));
    ui.connect("127.0.0.1", port, "/ws/ui", kTimeout);
    next_of_type(ui, "ui_hello");
    auto ack_of = [&](WsClient& ws, const std::string& message) {
        ws.send(message, kTimeout);
        return next_of_type(ws, "ack");
    };
    const std::vector<std::pair<std::string, std::string>> refused = {
        {"not json", "JSON object"},
        {R"({"type":"launch","id":1})", "'type' must be"},
        {R"({"type":"control","id":2,"command":"agc"})", "'command' must be a JSON object"},
        {R"({"type":"control","id":3,"command":{"command":"agc_gain","area":"int","ki_per_s":-5}})",
         "ki_per_s"},
        {R"({"type":"reference","id":4,"vpp":"pem","p_ref_mw":"high"})", "p_ref_mw"},
        {R"({"type":"reference","id":5,"vpp":"nope","p_ref_mw":1})", "no such VPP"},
        {R"({"type":"control","id":6,"command":{"command":"controller","controller":"agc"}})",
         "no grid process"}};
    for (const auto& [message, why] : refused) {
        const auto a = ack_of(ui, message);
        EXPECT_EQ(a["ok"], false) << message;
        EXPECT_NE(a["why"].get<std::string>().find(why), std::string::npos) << a.dump();
    }
    const auto ok = ack_of(ui, R"({"type":"reference","id":9,"vpp":"pem","p_ref_mw":1.25})");
    EXPECT_EQ(ok["ok"], true) << ok.dump();
    EXPECT_EQ(ok["id"], 9);
    EXPECT_DOUBLE_EQ(nlohmann::json::parse(server.state_json())["vpp"]["pem"]["p_ref_mw"], 1.25);

    // A viewer's control is refused by the server, not only hidden by the page.
    WsClient watch;
    watch.set_handshake_headers(browser(viewer, ws_origin(port)));
    watch.connect("127.0.0.1", port, "/ws/ui", kTimeout);
    next_of_type(watch, "ui_hello");
    const auto v = ack_of(watch, R"({"type":"reference","id":1,"vpp":"pem","p_ref_mw":3})");
    EXPECT_EQ(v["ok"], false);
    EXPECT_NE(v["why"].get<std::string>().find("viewer"), std::string::npos) << v.dump();

    // Over 4 KB: the server closes with 1009 (message too big), and goes on serving.
    ui.send(R"({"type":"control","pad":")" + std::string(5000, 'x') + R"("})", kTimeout);
    EXPECT_THROW(
        {
            for (int i = 0; i < 100; ++i) ui.receive(kTimeout);
        },
        core::IoError);
    EXPECT_EQ(ui.close_code(), 1009);
    // Far over (past the 64 KB Beast reads at most): the connection is dropped.
    // The drop may come while the message is still being sent, or at the next read.
    EXPECT_THROW(
        {
            watch.send(std::string(70000, '{'), kTimeout);
            for (int i = 0; i < 100; ++i) watch.receive(kTimeout);
        },
        core::IoError);
    EXPECT_EQ(get(port, "/healthz").status, 200);

    // A session that ended (signed out elsewhere) no longer steers its open stream.
    const std::string again = sign_in(port, "op");
    WsClient stale_ui;
    stale_ui.set_handshake_headers(browser(again, ws_origin(port)));
    stale_ui.connect("127.0.0.1", port, "/ws/ui", kTimeout);
    next_of_type(stale_ui, "ui_hello");
    request(port, "DELETE", "/api/session", "", browser(again));
    const auto stale = ack_of(stale_ui, R"({"type":"reference","id":10,"vpp":"pem","p_ref_mw":2})");
    EXPECT_EQ(stale["ok"], false);
    EXPECT_NE(stale["why"].get<std::string>().find("sign in again"), std::string::npos);
}

// Whether `ws` ends (the server closes it) after a message that says to sign in again,
// within `max_frames` frames (a bound on a hang only: it ends at the next 100 ms tick).
bool ends_signed_out(WsClient& ws, int max_frames = 1000) {
    std::string last;
    try {
        for (int i = 0; i < max_frames; ++i) {
            const auto text = ws.receive(kTimeout);
            if (!text) return false;
            last = *text;
        }
    } catch (const core::IoError&) {
        return last.find("sign in again") != std::string::npos;
    }
    return false;
}

// Probe 6: a stream went on (50 frames in 5 s) after its sign-out and after its token's
// revocation in the credential file; only a control checked the role. Each frame checks it.
TEST(Dashboard, AStreamEndsAtSignOutAndAtItsTokensRevocation) {
    const fs::path dir = packetgrid::testing::temp_dir("pg-ui-revoke");
    fs::create_directories(dir);
    CredentialStore store(dir / "credentials.db");
    const std::string watcher = store.add_principal("watcher", Role::kViewer);
    VppServerOptions o = options();
    o.credential_file = dir / "credentials.db";
    VppServer server(o);
    server.start();
    const std::uint16_t port = server.port();

    const std::string op = sign_in(port, "op");
    WsClient signed_out;
    signed_out.set_handshake_headers(browser(op, ws_origin(port)));
    signed_out.connect("127.0.0.1", port, "/ws/ui", kTimeout);
    next_of_type(signed_out, "ui");
    EXPECT_EQ(request(port, "DELETE", "/api/session", "", browser(op)).status, 200);
    EXPECT_TRUE(ends_signed_out(signed_out));

    const std::string session = sign_in(port, watcher);
    WsClient by_session, by_token;
    by_session.set_handshake_headers(browser(session, ws_origin(port)));
    by_session.connect("127.0.0.1", port, "/ws/ui", kTimeout);
    by_token.set_handshake_headers({{"Authorization", "Bearer " + watcher}});
    by_token.connect("127.0.0.1", port, "/ws/ui", kTimeout);
    next_of_type(by_session, "ui");
    next_of_type(by_token, "ui");
    // `operators revoke` while the server runs: it rereads the file within a second.
    ASSERT_TRUE(store.revoke_principal("watcher"));
    EXPECT_TRUE(ends_signed_out(by_session));
    EXPECT_TRUE(ends_signed_out(by_token));
    EXPECT_EQ(request(port, "GET", "/api/session", "", browser(session)).status, 401);
    fs::remove_all(dir);
}

// Probe 12: a read-only stream was dropped at every idle timeout (30 s; pings were off).
// With a 3 s timeout, a reader that only reads gets 60 frames (six seconds' worth, two
// timeouts) on one stream; one that never reads (and so never answers a ping) is closed as
// timed out. The reader answers a ping while it reads, so the timeout must leave room for a
// stall of the test process on a busy machine: the server pings at half the timeout and
// waits the other half, 1.5 s, for the pong.
TEST(Dashboard, AListeningStreamOutlivesTheIdleTimeoutAndADeadOneCloses) {
    VppServerOptions o = options();
    o.io_timeout_s = 3.0;
    VppServer server(o);
    server.start();
    const std::uint16_t port = server.port();
    const auto timeouts = [&] {
        return nlohmann::json::parse(server.state_json())["server"]["timeouts"].get<int>();
    };
    WsClient reader;
    reader.set_handshake_headers({{"Authorization", "Bearer view"}});
    reader.connect("127.0.0.1", port, "/ws/ui", kTimeout);
    for (int i = 0; i < 60; ++i) ASSERT_FALSE(next_of_type(reader, "ui").empty()) << i;
    EXPECT_EQ(timeouts(), 0);
    WsClient dead;
    dead.set_handshake_headers({{"Authorization", "Bearer view"}});
    dead.connect("127.0.0.1", port, "/ws/ui", kTimeout);
    EXPECT_TRUE(packetgrid::testing::eventually([&] { return timeouts() >= 1; }));
    for (int i = 0; i < 5; ++i) ASSERT_FALSE(next_of_type(reader, "ui").empty()) << i;
}

// Probe 15: 520 grid_live events of 0.9 MB once filled the event log, and every dashboard's
// hello went over the queued-bytes cap (the stream was closed before it began). An event
// over kMaxLiveEventBytes is refused to the grid side; the log keeps at most
// UiFeed::kMaxEventLogBytes, so a hello fits under a cap of 2 MiB.
TEST(Dashboard, AnOversizeGridEventIsRefusedAndTheHelloStaysUnderTheCap) {
    VppServerOptions o = options();
    o.max_queued_bytes = o.max_queued_bytes_total = 2u << 20;
    VppServer server(o);
    server.start();
    const std::uint16_t port = server.port();
    WsClient grid;
    ASSERT_TRUE(connect_grid(grid, port));
    const std::string text(7000, 'x');  // under the limit, 120 to a sample of 840 kB
    for (int k = 0; k < 6; ++k) {
        nlohmann::json events = nlohmann::json::array();
        for (int e = 0; e < 120; ++e)
            events.push_back({{"t_s", k}, {"kind", "note"}, {"text", text}});
        grid.send(encode_grid_live(nlohmann::json{{"t_s", k}, {"events", events}}.dump()),
                  kTimeout);
    }
    // An error's answer to a message after them: the samples have been taken.
    GridServerMessage m;
    std::string why;
    grid.send(R"({"v":1,"type":"reference"})", kTimeout);
    ASSERT_TRUE(parse_grid_server_message(*grid.receive(kTimeout), &m, &why)) << why;
    WsClient ui;
    ui.set_handshake_headers({{"Authorization", "Bearer view"}});
    ui.connect("127.0.0.1", port, "/ws/ui", kTimeout);
    const auto first = ui.receive(kTimeout);
    ASSERT_TRUE(first.has_value());
    const auto j = nlohmann::json::parse(*first);
    EXPECT_EQ(j["type"], "ui_hello");
    // The log's bytes and the hello's few fields around them.
    EXPECT_LE(first->size(), detail::UiFeed::kMaxEventLogBytes + 1024);
    EXPECT_GT(j["events"].size(), 0u);
    const nlohmann::json too_big = {{"t_s", 7}, {"kind", "note"}, {"text", std::string(9000, 'y')}};
    grid.send(encode_grid_live(nlohmann::json{{"t_s", 7}, {"events", {too_big}}}.dump()), kTimeout);
    ASSERT_TRUE(parse_grid_server_message(*grid.receive(kTimeout), &m, &why)) << why;
    EXPECT_EQ(m.type, GridServerMessage::Type::kError);
    EXPECT_NE(m.text.find("'sample.events' item 0"), std::string::npos) << m.text;
    WsClient later;
    later.set_handshake_headers({{"Authorization", "Bearer view"}});
    later.connect("127.0.0.1", port, "/ws/ui", kTimeout);
    const auto later_hello = later.receive(kTimeout);
    ASSERT_TRUE(later_hello.has_value());
    EXPECT_EQ(later_hello->find(std::string(100, 'y')), std::string::npos);
}

}  // namespace
}  // namespace packetgrid::net
