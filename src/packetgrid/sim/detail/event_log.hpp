// SPDX-License-Identifier: MIT
#pragma once

#include <fmt/format.h>

#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

namespace packetgrid::sim::detail {

/// What happened during a run, for summary.json's "events" (scenario events, AGC limit
/// events, MPC fallbacks, operator commands) and, with progress on, for the person watching.
class EventLog {
  public:
    EventLog(std::string run_name, bool progress)
        : run_name_(std::move(run_name)), progress_(progress) {}

    /// Records `entry`; prints "[run] <line>" on stderr with progress on (an empty line is
    /// not printed).
    void add(nlohmann::ordered_json entry, const std::string& line) {
        entries_.push_back(std::move(entry));
        say(line);
    }
    /// Prints "[run] <line>" on stderr with progress on.
    void say(const std::string& line) const {
        if (progress_ && !line.empty()) fmt::print(stderr, "[{}] {}\n", run_name_, line);
    }
    bool progress() const { return progress_; }
    const nlohmann::ordered_json& entries() const { return entries_; }

  private:
    std::string run_name_;
    bool progress_;
    nlohmann::ordered_json entries_ = nlohmann::ordered_json::array();
};

}  // namespace packetgrid::sim::detail
