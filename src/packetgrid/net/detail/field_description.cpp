// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/field_description.hpp"

#include <nlohmann/json.hpp>
#include <string_view>
#include <type_traits>

#include "packetgrid/net/hub_figures.hpp"
#include "packetgrid/pem/virtual_battery.hpp"

namespace packetgrid::net::detail {

std::string field_description_json() {
    using json = nlohmann::ordered_json;
    json report = json::array(), hub = json::array(), counters = json::array();
    pem::VirtualBatteryReport::fields([&](const char* key, auto, const pem::ReportFieldInfo& info) {
        report.push_back(
            {{"key", key},
             {"unit", info.unit},
             {"doc", info.doc},
             {"live", info.live},
             {"timeseries", info.timeseries_decimals != pem::ReportFieldInfo::kNotRecorded}});
    });
    HubState::fields([&](const char* key, auto member, const char* unit, const char* doc) {
        // The page shows a count as it is and a quantity to three decimals (0.000 MW, not 0).
        using T = std::remove_reference_t<decltype(HubState{}.*member)>;
        hub.push_back({{"key", key},
                       {"unit", unit},
                       {"doc", doc},
                       {"decimals", std::is_integral_v<T> ? 0 : 3}});
        // The state of charge the operator API adds after the energies (server_status.cpp).
        if (std::string_view(key) == "e_capacity_mwh")
            hub.push_back(
                {{"key", "soc"}, {"unit", ""}, {"doc", "state of charge"}, {"decimals", 3}});
    });
    HubCounters::fields([&](const char* key, auto, const char* doc) {
        counters.push_back({{"key", key}, {"doc", doc}});
    });
    return json{{"report", report}, {"hub", hub}, {"counters", counters}}.dump(2) + "\n";
}

}  // namespace packetgrid::net::detail
