// SPDX-License-Identifier: MIT
// The dashboard's live stream, measured: a VPP server in this process, one /ws/ui client
// signed in as a viewer, the frames counted over N seconds of wall time (the server sends
// one every 100 ms). Prints frames per second and the spacing of the frames' own times.
// This is where the stream's rate is measured; the tests only check that frames are never
// closer than 100 ms (tests/net/dashboard_test.cpp).
//
//     build/bin/ui_stream_rate [seconds, default 10]
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <vector>

#include "packetgrid/net/credentials.hpp"
#include "packetgrid/net/vpp_server.hpp"
#include "packetgrid/net/ws_client.hpp"

namespace pg = packetgrid;

int main(int argc, char** argv) {
    const double seconds = argc > 1 ? std::atof(argv[1]) : 10.0;
    pg::net::VppServerOptions o;
    o.port = 0;
    o.credentials.add_principal_token("viewer", pg::net::Role::kViewer, "view");
    pg::net::VppServer server(o);
    server.start();
    pg::net::WsClient ui;
    ui.set_handshake_headers({{"Authorization", "Bearer view"}});
    ui.connect("127.0.0.1", server.port(), "/ws/ui", 10.0);
    std::vector<double> t_s;
    const auto start = std::chrono::steady_clock::now();
    const auto until = start + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < until) {
        const auto text = ui.receive(10.0);
        if (!text) break;
        const auto j = nlohmann::json::parse(*text, nullptr, false);
        if (j.is_object() && j["type"] == "ui") t_s.push_back(j["t_s"].get<double>());
    }
    const double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::vector<double> gaps_ms;
    for (std::size_t i = 1; i < t_s.size(); ++i) gaps_ms.push_back(1e3 * (t_s[i] - t_s[i - 1]));
    std::sort(gaps_ms.begin(), gaps_ms.end());
    auto at = [&](double q) {
        return gaps_ms.empty()
                   ? 0.0
                   : gaps_ms[static_cast<std::size_t>(q * static_cast<double>(gaps_ms.size() - 1))];
    };
    fmt::print(
        "{} ui frames in {:.2f} s: {:.2f} frames/s (target 10); spacing ms min {:.1f} "
        "p50 {:.1f} p99 {:.1f} max {:.1f}\n",
        t_s.size(), wall_s, static_cast<double>(t_s.size()) / wall_s, at(0.0), at(0.5), at(0.99),
        at(1.0));
    return 0;
}
