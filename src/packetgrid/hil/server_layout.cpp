// SPDX-License-Identifier: MIT
#include "packetgrid/hil/server_layout.hpp"

#include <fmt/format.h>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/sim/engine.hpp"

namespace packetgrid::hil {

std::vector<net::HubOptions> hub_options(const sim::Scenario& sc) {
    std::vector<net::HubOptions> hubs;
    for (std::size_t i = 0; i < sc.vpps.size(); ++i) {
        const auto& v = sc.vpps[i];
        if (v.kind != sim::VppKind::kFleet) continue;
        net::HubOptions h;
        h.vpp = v.name;
        h.step_s = v.vpp.fleet.device_step_s;
        h.packet_s = v.vpp.fleet.pem.packet_s;
        h.coordinator = v.vpp.coordinator;
        h.seed = sim::vpp_seed(sc.seed, i);
        h.offer_mw = v.vpp.offer_mw;
        // Decisions count from the devices' first lockstep report, as the in-process fleet
        // counts them (online, the count only rotates the coordinator's ledger).
        h.step_offset = static_cast<std::uint64_t>(v.vpp.fleet.lockstep_first_step());
        hubs.push_back(h);
    }
    if (hubs.empty())
        throw core::ConfigError(fmt::format("{}: no fleet VPP to serve", sc.source.string()));
    return hubs;
}

std::size_t fleet_vpp_index(const sim::Scenario& sc, const std::string& name) {
    for (std::size_t i = 0; i < sc.vpps.size(); ++i)
        if (sc.vpps[i].kind == sim::VppKind::kFleet && (name.empty() || sc.vpps[i].name == name))
            return i;
    throw core::ConfigError(
        name.empty() ? fmt::format("{}: the scenario has no fleet VPP", sc.source.string())
                     : fmt::format("{}: no fleet VPP named '{}'", sc.source.string(), name));
}

}  // namespace packetgrid::hil
