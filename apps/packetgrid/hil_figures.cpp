// SPDX-License-Identifier: MIT
#include "hil_figures.hpp"

#include <algorithm>
#include <fstream>

namespace fs = std::filesystem;

nlohmann::json last_json_line(const fs::path& log_file) {
    nlohmann::json j;
    std::ifstream log(log_file);
    for (std::string line; std::getline(log, line);)
        if (!line.empty() && line.front() == '{') j = nlohmann::json::parse(line, nullptr, false);
    return j;
}

nlohmann::ordered_json network_section(const nlohmann::json& state, const std::string& vpp) {
    const auto& k = state["vpp"][vpp]["counters"];
    nlohmann::ordered_json net;
    // Requests decided over the network (in lockstep, the in-process run's count).
    net["requests"] = k["requests_decided"];
    net["requests_received"] = k["requests"];
    net["grants"] = k["grants"];
    net["statuses"] = k["statuses"];
    net["errors"] = k["errors"];
    // Device-steps the server closed on the report deadline without the device's report.
    net["reports_missing"] = k["reports_missing"];
    net["packets"] = {{"active", k["packets_active"]},
                      {"completed", k["packets_completed"]},
                      {"opted_out", k["packets_opted_out"]},
                      {"lost", k["packets_lost"]}};
    return net;
}

nlohmann::json combined_shard_state(const std::vector<nlohmann::json>& states,
                                    const std::string& vpp) {
    nlohmann::json out = states.front();
    auto& k = out["vpp"][vpp]["counters"];
    for (std::size_t i = 1; i < states.size(); ++i) {
        if (!states[i].is_object()) return {};
        for (const auto& [name, v] : states[i]["vpp"][vpp]["counters"].items()) {
            if (name.ends_with("_ms"))
                k[name] = std::max(k[name].get<double>(), v.get<double>());
            else if (v.is_number_integer())
                k[name] = k[name].get<std::int64_t>() + v.get<std::int64_t>();
        }
    }
    return out;
}
