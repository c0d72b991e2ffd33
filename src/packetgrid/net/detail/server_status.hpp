// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the server's state as the operator reads it (GET /api/state,
// the dashboard's frames; docs/protocol.md, "Endpoints"): each VPP's view and counters,
// and the server's own counters, gathered from the parts that keep them.

#include <nlohmann/json.hpp>

#include "packetgrid/net/detail/broker_channel.hpp"
#include "packetgrid/net/detail/device_channel.hpp"
#include "packetgrid/net/detail/durable_ledger.hpp"
#include "packetgrid/net/detail/listener.hpp"
#include "packetgrid/net/hub.hpp"

namespace packetgrid::net::detail {

/// A VPP's view at server time `t_s`: its state, role and counters with its latencies.
nlohmann::ordered_json hub_json(const Hub& h, double t_s);

/// The counters of the server's parts, in the order /api/state shows them (a part the server
/// does not have counts nothing).
struct ServerCounterParts {
    const ListenerCounters& listener;
    const DeviceChannel* devices = nullptr;
    const DurableLedger* ledger = nullptr;
    const BrokerChannel* broker = nullptr;
};
nlohmann::ordered_json server_json(const ServerCounterParts& parts);

}  // namespace packetgrid::net::detail
