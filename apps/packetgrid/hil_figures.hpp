// SPDX-License-Identifier: MIT
#pragma once
// What `packetgrid hil` adds to a run's summary.json from its servers and its emulator
// (the "net" section, docs/protocol.md).

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

/// The emulator's last JSON line in its log: request-to-grant as the devices see it.
nlohmann::json last_json_line(const std::filesystem::path& log_file);

/// What the server's counters say of the run, as summary.json's "net" section.
nlohmann::ordered_json network_section(const nlohmann::json& state, const std::string& vpp);

/// The shards' counters added up, as one server's state would show them (decision latency:
/// the slowest shard's); null if a shard's state is unreadable.
nlohmann::json combined_shard_state(const std::vector<nlohmann::json>& states,
                                    const std::string& vpp);
