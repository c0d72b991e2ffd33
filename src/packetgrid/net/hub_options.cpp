// SPDX-License-Identifier: MIT
#include "packetgrid/net/hub_options.hpp"

#include "packetgrid/core/options.hpp"

namespace packetgrid::net {

const char* to_string(HubRole role) {
    switch (role) {
        case HubRole::kWhole:
            return "whole";
        case HubRole::kShard:
            return "shard";
        case HubRole::kAggregator:
            return "aggregator";
    }
    return "?";
}

bool HubOptions::is_valid(core::Refusal* why) const {
    PG_CHECK_OPTION(why, vpp, !vpp.empty() && vpp.size() <= 64);
    PG_CHECK_OPTION(why, step_s, step_s > 0.0 && step_s <= 3600.0);
    PG_CHECK_OPTION(why, packet_s, packet_s >= step_s && packet_s <= 86400.0);
    PG_CHECK_OPTION(why, max_devices, max_devices > 0);
    PG_CHECK_OPTION(why, max_messages_per_device_s, max_messages_per_device_s > 0.0);
    PG_CHECK_OPTION(why, report_deadline_s, report_deadline_s > 0.0 && report_deadline_s <= 3600.0);
    PG_CHECK_OPTION(why, offer_mw, offer_mw >= 0.0 && offer_mw < 1e6);
    return coordinator.is_valid(why);
}

bool ShardPlace::is_valid(core::Refusal* why) const {
    PG_CHECK_OPTION(why, shards, shards >= 1 && shards <= 1024);
    PG_CHECK_OPTION(why, shard, shard >= 0 && shard < shards);
    return true;
}

}  // namespace packetgrid::net
