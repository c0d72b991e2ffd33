// SPDX-License-Identifier: MIT
#include "packetgrid/sim/detail/events.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace packetgrid::sim::detail {

std::vector<int> load_rows(const Scenario& sc,
                           const grid::Case& c,
                           const std::string& area,
                           const std::vector<int>& buses) {
    std::vector<int> rows;
    for (std::size_t b = 0; b < c.buses.size(); ++b) {
        const bool in_area = !area.empty() && sc.area_name(c.buses[b].area) == area;
        const bool listed = std::find(buses.begin(), buses.end(), c.buses[b].number) != buses.end();
        if (in_area || listed) rows.push_back(static_cast<int>(b));
    }
    return rows;
}

std::vector<ScheduledEvent> schedule_events(const Scenario& sc, const grid::GridModel& g) {
    const auto& c = g.grid_case();
    std::vector<ScheduledEvent> out;
    for (std::size_t i = 0; i < sc.events.size(); ++i) {
        const EventSpec& e = sc.events[i];
        const std::string path = fmt::format("event[{}]", i);
        ScheduledEvent s;
        s.at = core::SimTime::from_seconds(e.t_s);
        s.kind = e.kind;
        s.delta_mw = e.delta_mw;
        switch (e.kind) {
            case EventKind::kLoadStep:
                for (int bus : e.buses)
                    if (c.bus_index(bus) < 0)
                        sc.refuse(path, "buses", std::to_string(bus), "bus numbers of the case");
                s.bus_rows = load_rows(sc, c, e.area, e.buses);
                if (s.bus_rows.empty())
                    sc.refuse(path, "area", core::value_text(e.area), "an area of the grid");
                break;
            case EventKind::kMachineTrip:
                for (int m = 0; m < g.machines(); ++m)
                    if (g.machine_name(m) == e.unit) s.machine = m;
                if (s.machine < 0)
                    sc.refuse(path, "unit", core::value_text(e.unit), "a machine of the grid");
                break;
            case EventKind::kBranchTrip:
                if (e.branch > static_cast<std::int64_t>(c.branches.size()))
                    sc.refuse(path, "branch", std::to_string(e.branch),
                              fmt::format("a branch row of the case (1..{})", c.branches.size()));
                s.branch = static_cast<int>(e.branch - 1);
                break;
        }
        out.push_back(std::move(s));
    }
    return out;
}

void apply_event(const ScheduledEvent& e, grid::GridModel& g) {
    switch (e.kind) {
        case EventKind::kLoadStep:
            g.step_load(e.bus_rows, e.delta_mw);
            break;
        case EventKind::kMachineTrip:
            g.trip_machine(e.machine);
            break;
        case EventKind::kBranchTrip:
            g.trip_branch(e.branch);
            break;
    }
}

}  // namespace packetgrid::sim::detail
