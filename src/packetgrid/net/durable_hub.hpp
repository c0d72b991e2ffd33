// SPDX-License-Identifier: MIT
#pragma once
// What the VPP server's durable state keeps of a hub (docs/security.md, "Durable state"):
// every device's registration, sequence mark and running packet, the reference and the
// counters.

#include <cstdint>
#include <vector>

#include "packetgrid/net/hub_figures.hpp"
#include "packetgrid/net/protocol.hpp"

namespace packetgrid::net {

/// A device as the durable state keeps it: its registration, its sequence high-water mark
/// and its packet, if one is running (times in server seconds).
struct DurableDevice {
    std::uint32_t id = 0;
    DeviceKind kind = DeviceKind::kWaterHeater;
    double rating_kw = 0.0, e_cap_j = 0.0;
    std::uint64_t last_seq = 0;
    bool has_seq = false;
    bool packet = false;
    PacketMode packet_mode = PacketMode::kCharge;
    double packet_start_s = 0.0, packet_end_s = 0.0;
};

/// What the durable state stores of a hub: the devices that changed, the reference, the
/// counters.
struct DurableHub {
    std::vector<DurableDevice> devices;
    double p_ref_mw = 0.0;
    HubCounters counters;
};

}  // namespace packetgrid::net
