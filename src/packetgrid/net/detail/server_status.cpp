// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/server_status.hpp"

#include "packetgrid/core/percentile.hpp"

namespace packetgrid::net::detail {

namespace {
double percentile(std::span<const double> v, double q) {
    return core::percentile(std::vector<double>(v.begin(), v.end()), q);
}
}  // namespace

nlohmann::ordered_json hub_json(const Hub& h, double t_s) {
    nlohmann::ordered_json v;
    const HubState st = h.state(t_s);
    HubState::fields([&](const char* key, auto HubState::*field, const char*, const char*) {
        v[key] = st.*field;
        // The state of charge follows the energy fields, as the page reads it.
        if (std::string_view(key) == "e_capacity_mwh")
            v["soc"] = st.e_capacity_mwh > 0.0 ? st.e_mwh / st.e_capacity_mwh : 0.0;
    });
    v["role"] = to_string(h.role());
    if (h.role() != HubRole::kWhole) v["shards"] = h.place().shards;
    if (h.role() == HubRole::kShard) v["shard"] = h.place().shard;
    auto& k = v["counters"];
    const HubCounters& c = h.counters();
    HubCounters::fields([&](const char* name, std::int64_t HubCounters::*field, const char*) {
        k[name] = c.*field;
    });
    const HubLatencies l = h.latencies();
    k["request_to_decision_p50_ms"] = percentile(l.request_to_decision_ms, 0.5);
    k["request_to_decision_p99_ms"] = percentile(l.request_to_decision_ms, 0.99);
    if (h.role() == HubRole::kAggregator) {
        k["step_completion_p50_ms"] = percentile(l.step_completion_ms, 0.5);
        k["step_completion_p99_ms"] = percentile(l.step_completion_ms, 0.99);
    }
    for (int e = 0; e < kErrorCodeCount; ++e)
        k["errors_by_code"][to_string(static_cast<ErrorCode>(e))] = c.errors_by_code[e];
    return v;
}

nlohmann::ordered_json server_json(const ServerCounterParts& p) {
    const ListenerCounters& l = p.listener;
    const DeviceChannelCounters d = p.devices ? p.devices->counters() : DeviceChannelCounters{};
    const BrokerChannelCounters b = p.broker ? p.broker->counters() : BrokerChannelCounters{};
    return {{"connections_open", l.connections_open},
            {"connections_accepted", l.connections_accepted},
            {"connections_refused", l.connections_refused},
            {"frames", l.frames + b.device_frames},
            {"items", d.items},
            {"oversize_closes", l.oversize_closes},
            {"rate_limited_frames", d.rate_limited_frames},
            {"timeouts", l.timeouts},
            {"http_requests", l.http_requests},
            {"http_errors", l.http_errors},
            {"unauthenticated_closes", d.unauthenticated_closes},
            {"slow_consumer_closes", l.slow_consumer_closes},
            {"revoked_closes", d.revoked_closes},
            {"tls_failures", l.tls_failures},
            {"accept_errors", l.accept_errors},
            {"handler_exceptions", l.handler_exceptions},
            {"state_commits", p.ledger ? p.ledger->commits() : 0},
            {"broker_unrouted", b.unrouted},
            {"broker_device_links", b.device_links},
            {"broker_device_links_open", b.device_links_open}};
}

}  // namespace packetgrid::net::detail
