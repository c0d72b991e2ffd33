// SPDX-License-Identifier: MIT
// The operator's dashboard as the server serves it (docs/dashboard.md): the page and the
// plotting library come from the binary itself, byte for byte the files of web/, with a
// Content-Security-Policy that keeps the page to this server; --web-root serves a folder's
// own files instead; no other path reaches a file.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "net_test_support.hpp"
#include "packetgrid/net/vpp_server.hpp"
#include "packetgrid/net/ws_client.hpp"
#include "test_support.hpp"

namespace packetgrid::net {
namespace {

namespace fs = std::filesystem;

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

}  // namespace
}  // namespace packetgrid::net
