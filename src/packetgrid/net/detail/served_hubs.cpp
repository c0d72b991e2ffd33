// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/served_hubs.hpp"

#include "packetgrid/net/aggregator_hub.hpp"
#include "packetgrid/net/lockstep_hub.hpp"
#include "packetgrid/net/shard_hub.hpp"
#include "packetgrid/net/vpp_server.hpp"

namespace packetgrid::net::detail {

namespace {

template <class H>
ServedHub served(std::unique_ptr<H> h) {
    ServedHub s;
    s.hub = h.get();
    if constexpr (std::is_base_of_v<DeviceHub, H>) s.devices = h.get();
    if constexpr (std::is_base_of_v<GridVpp, H>) s.grid = h.get();
    if constexpr (std::is_base_of_v<BrokerPeer, H>) s.broker = h.get();
    if constexpr (std::is_base_of_v<TimedHub, H>) s.timed = h.get();
    if constexpr (std::is_same_v<H, OnlineHub>) s.online = h.get();
    s.owner = std::move(h);
    return s;
}

ServedHub make_hub(const VppServerOptions& o, const HubOptions& h, const pem::Coordinator* warm) {
    switch (o.role) {
        case HubRole::kShard:
            return served(std::make_unique<ShardHub>(h, ShardPlace{o.shard, o.shards}));
        case HubRole::kAggregator: {
            auto a = std::make_unique<AggregatorHub>(h, o.shards);
            if (warm) a->warm_start(*warm);
            return served(std::move(a));
        }
        case HubRole::kWhole:
            break;
    }
    if (!o.lockstep) return served(std::make_unique<OnlineHub>(h));
    auto l = std::make_unique<LockstepHub>(h);
    if (warm) l->warm_start(*warm);
    return served(std::move(l));
}

}  // namespace

std::vector<ServedHub> make_hubs(const VppServerOptions& o,
                                 std::shared_ptr<const Credentials> credentials,
                                 const std::vector<const pem::Coordinator*>& warm) {
    std::vector<ServedHub> hubs;
    for (std::size_t i = 0; i < o.vpps.size(); ++i) {
        HubOptions h = o.vpps[i];
        h.credentials = credentials;
        hubs.push_back(make_hub(o, h, i < warm.size() ? warm[i] : nullptr));
    }
    return hubs;
}

int hub_index(const std::vector<ServedHub>& hubs, std::string_view vpp) {
    if (vpp.empty()) return 0;
    for (std::size_t i = 0; i < hubs.size(); ++i)
        if (hubs[i].vpp() == vpp) return static_cast<int>(i);
    return -1;
}

}  // namespace packetgrid::net::detail
