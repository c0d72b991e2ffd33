// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the hubs a VPP server runs, one per VPP, made for the part the
// server plays (docs/scale-out.md), each with the facets its channels see (hub.hpp).

#include <memory>
#include <string>
#include <vector>

#include "packetgrid/net/hub.hpp"
#include "packetgrid/net/online_hub.hpp"
#include "packetgrid/pem/coordinator.hpp"

namespace packetgrid::net {
struct VppServerOptions;
}  // namespace packetgrid::net

namespace packetgrid::net::detail {

/// One VPP of the server: the hub and its facets (null where the hub has none).
struct ServedHub {
    std::unique_ptr<Hub> owner;
    Hub* hub = nullptr;
    DeviceHub* devices = nullptr;
    GridVpp* grid = nullptr;
    BrokerPeer* broker = nullptr;
    TimedHub* timed = nullptr;
    OnlineHub* online = nullptr;  ///< periods on the server's clock
    const std::string& vpp() const { return hub->vpp(); }
};

/// The server's hubs: OnlineHub or LockstepHub for a whole VPP, ShardHub for a shard,
/// AggregatorHub for an aggregator. `warm` (per VPP, may hold nulls) starts a lockstep
/// hub's or an aggregator's coordinator from a copy. Throws core::ConfigError for bad options.
std::vector<ServedHub> make_hubs(const VppServerOptions& o,
                                 std::shared_ptr<const Credentials> credentials,
                                 const std::vector<const pem::Coordinator*>& warm);

/// The index of VPP `vpp` ("" = the first), -1 if there is none.
int hub_index(const std::vector<ServedHub>& hubs, std::string_view vpp);

}  // namespace packetgrid::net::detail
