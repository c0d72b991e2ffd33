// SPDX-License-Identifier: MIT
// Uses the installed libraries and public headers only: a PEM fleet behind its coordinator,
// a scenario parsed from text, and the wire protocol. Prints "ok" and exits 0 when all
// behave.
#include <cstdio>

#include "packetgrid/core/version.hpp"
#include "packetgrid/net/protocol.hpp"
#include "packetgrid/pem/fleet_vpp.hpp"
#include "packetgrid/sim/scenario.hpp"

int main() {
    namespace pg = packetgrid;
    pg::pem::FleetVppOptions o;
    o.fleet.water_heaters.resize(1);
    o.fleet.water_heaters[0].count = 200;
    o.fleet.burn_in_h = 0.1;
    pg::pem::FleetVpp vpp(o, 7, nullptr);
    vpp.burn_in();
    const auto& r = vpp.step(0.05);
    const auto sc = pg::sim::parse_scenario(
        "name = \"c\"\n[[vpp]]\nname = \"pem\"\n[[vpp.devices]]\ntype = \"battery\"\ncount = 3\n",
        "consumer.toml");
    std::string frame = pg::net::encode_device_frame({pg::net::Heartbeat{}}, false);
    const bool ok = r.p_total_mw > 0.0 && sc.vpps.size() == 1 && !frame.empty();
    std::printf("packetgrid %s: %s\n", pg::core::kVersion, ok ? "ok" : "wrong");
    return ok ? 0 : 1;
}
