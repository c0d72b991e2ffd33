// SPDX-License-Identifier: MIT
#pragma once

#include <string>
#include <vector>

#include "packetgrid/core/sim_time.hpp"
#include "packetgrid/grid/dynamics.hpp"
#include "packetgrid/sim/scenario.hpp"

namespace packetgrid::sim::detail {

/// A scenario event resolved against the case: what it changes, by index.
struct ScheduledEvent {
    core::SimTime at;
    EventKind kind = EventKind::kLoadStep;
    std::vector<int> bus_rows;  ///< load_step
    double delta_mw = 0.0;      ///< load_step
    int machine = -1;           ///< machine_trip
    int branch = -1;            ///< branch_trip, 0-based row
};

/// Resolves every [[event]]; throws ConfigError at the key that names something the case
/// does not have (an area, a bus, a machine, a branch row).
std::vector<ScheduledEvent> schedule_events(const Scenario& sc, const grid::GridModel& g);

/// The rows of the buses in the area named `area` (none if "") and of the buses numbered
/// `buses` (those the case has), in case order.
std::vector<int> load_rows(const Scenario& sc,
                           const grid::Case& c,
                           const std::string& area,
                           const std::vector<int>& buses);

void apply_event(const ScheduledEvent& e, grid::GridModel& g);

}  // namespace packetgrid::sim::detail
