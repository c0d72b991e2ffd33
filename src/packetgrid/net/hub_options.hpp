// SPDX-License-Identifier: MIT
#pragma once
// How the VPP server runs one VPP (docs/protocol.md): its decision period and packets, its
// coordinator, the limits on its devices, and which part of a sharded VPP a server plays.

#include <cstdint>
#include <memory>
#include <string>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/credentials.hpp"
#include "packetgrid/pem/coordinator.hpp"

namespace packetgrid::net {

/// Which part of its VPPs a server plays (docs/scale-out.md): each a type of hub of its own
/// (online_hub.hpp, lockstep_hub.hpp, shard_hub.hpp, aggregator_hub.hpp).
enum class HubRole : std::uint8_t {
    kWhole,       ///< every device of the VPP, and its state to the grid side
    kShard,       ///< the devices of one shard; each step's sums and requests to the broker
    kAggregator,  ///< no devices; the shards' reports combined into the VPP the grid sees
};
const char* to_string(HubRole role);

/// One VPP as a hub runs it, whatever its role.
struct HubOptions {
    std::string vpp = "pem";
    /// Decision period (the devices' step), seconds.
    double step_s = 2.0;
    /// Packet length, seconds (a whole number of periods).
    double packet_s = 180.0;
    pem::CoordinatorOptions coordinator;
    std::uint64_t seed = 1;
    /// Who the devices are: a hello must carry the device's own credential. Null: every
    /// device is refused (the server sets the credentials it loaded).
    std::shared_ptr<const Credentials> credentials;
    /// Registered devices at most (memory bound against a hello flood).
    std::size_t max_devices = 2'000'000;
    /// Messages one device may send per second (a burst of one second's worth, at least
    /// four); beyond it its messages are refused as rate_limited.
    double max_messages_per_device_s = 100.0;
    /// How long a state waits for missing reports, seconds of server time: after it, the
    /// step (lockstep) or period (online) is published with the missing devices counted
    /// and their last report, or the ledger's expectation when they never reported, in
    /// their place (docs/protocol.md, "What the VPP's power is").
    double report_deadline_s = 10.0;
    /// The VPP's registered regulation capacity, MW: its reported limits are capped at it
    /// (0: no cap), as in-process.
    double offer_mw = 0.0;
    /// Decision index of t = 0 (the burn-in's length in periods), so that the coordinator's
    /// random draws line up with the in-process coordinator's.
    std::uint64_t step_offset = 0;
    bool is_valid(core::Refusal* why = nullptr) const;
};

/// A shard's place in its VPP: the devices whose shard_of_device() is `shard` of `shards`.
struct ShardPlace {
    int shard = 0, shards = 1;
    bool is_valid(core::Refusal* why = nullptr) const;
};

}  // namespace packetgrid::net
