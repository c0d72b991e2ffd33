// SPDX-License-Identifier: MIT
#include "packetgrid/pem/fleet_vpp.hpp"

#include <algorithm>
#include <cmath>

#include "packetgrid/core/options.hpp"

namespace packetgrid::pem {

FleetVpp::FleetVpp(const FleetVppOptions& options, std::uint64_t seed, core::ThreadPool* pool)
    : options_(core::require_valid(options, "vpp")),
      fleet_(options.fleet, seed, pool),
      coordinator_(options.coordinator, seed, fleet_.packet_steps(), fleet_.device_step_s()) {}

VirtualBatteryReport step_fleet(Fleet& fleet,
                                Coordinator& coordinator,
                                double p_ref_mw,
                                bool grant_all,
                                double offer_mw,
                                std::vector<std::uint8_t>& granted) {
    const FleetStepStats before = fleet.last_stats();
    const auto requests = fleet.requests();
    granted.assign(requests.size(), 0);
    DecisionInput in =
        period_input(static_cast<std::uint64_t>(fleet.steps_done()), before, p_ref_mw);
    in.grant_all = grant_all;
    const DecisionResult d = coordinator.decide(in, requests, granted);
    fleet.apply_grants(granted);
    return fleet_report(before, fleet.advance(), p_ref_mw, offer_mw, d.requests, d.grants,
                        coordinator.peak_expiry_mw_per_s());
}

void burn_in_fleet(Fleet& fleet,
                   Coordinator& coordinator,
                   const FleetVppOptions& options,
                   std::int64_t steps_done,
                   VirtualBatteryReport* last) {
    std::vector<std::uint8_t> granted;
    const bool grant_all = options.burn_in == BurnInMode::kUncoordinated;
    while (fleet.steps_done() < std::min(steps_done, fleet.burn_in_steps())) {
        const VirtualBatteryReport r =
            step_fleet(fleet, coordinator, 0.0, grant_all, options.offer_mw, granted);
        if (last) *last = r;
    }
}

void FleetVpp::burn_in(const std::atomic<bool>* stop) {
    // The steps are the same in any chunks; an hour's worth keeps a stop request heard.
    const auto chunk = std::max<std::int64_t>(1, std::llround(3600.0 / period_s()));
    for (std::int64_t done = fleet_.steps_done(); done < fleet_.burn_in_steps(); done += chunk) {
        if (stop != nullptr && stop->load()) throw core::Interrupted("burn-in interrupted");
        burn_in_fleet(fleet_, coordinator_, options_, done + chunk, &report_);
    }
}

const VirtualBatteryReport& FleetVpp::step(double p_ref_mw) {
    report_ = step_fleet(fleet_, coordinator_, p_ref_mw, false, options_.offer_mw, granted_);
    return report_;
}

std::optional<ClassBreakdown> FleetVpp::classes() const {
    ClassBreakdown b;
    for (int k = 0; k < kDeviceClasses; ++k) {
        const auto c = static_cast<DeviceClass>(k);
        b.devices[static_cast<std::size_t>(k)] = fleet_.class_count(c);
        b.stats[static_cast<std::size_t>(k)] = fleet_.class_stats(c);
    }
    b.ev_sessions = fleet_.ev_sessions();
    return b;
}

VirtualBatteryReport fleet_report(const FleetStepStats& before,
                                  const FleetStepStats& s,
                                  double p_ref_mw,
                                  double offer_mw,
                                  std::int64_t requests,
                                  std::int64_t grants,
                                  double peak_expiry_mw_per_s) {
    VirtualBatteryReport r;
    r.p_total_mw = s.p_mw;
    r.p_base_mw = before.p_base_mw;
    r.p_mw = s.p_mw - before.p_base_mw;
    r.p_ref_mw = p_ref_mw;
    r.e_mwh = s.e_mwh;
    r.e_capacity_mwh = s.e_capacity_mwh;
    r.soc = s.e_capacity_mwh > 0.0 ? s.e_mwh / s.e_capacity_mwh : 0.0;
    const double cap = offer_mw > 0.0 ? offer_mw : INFINITY;
    r.p_ch_max_mw = std::clamp(s.p_max_mw - s.p_base_mw, 0.0, cap);
    r.p_dis_max_mw = std::clamp(s.p_base_mw - s.p_min_mw, 0.0, cap);
    r.ramp_ch_mw_per_s = std::max(0.0, s.ramp_up_mw_per_s - peak_expiry_mw_per_s);
    r.ramp_dis_mw_per_s = s.ramp_down_mw_per_s;
    r.requests = requests;
    r.grants = grants;
    r.devices_on = s.devices_on;
    r.opted_out = s.opted_out;
    r.optout_events = s.optout_events;
    r.qos_violations = s.qos_violations;
    r.draw_excursions = s.draw_excursions;
    return r;
}

}  // namespace packetgrid::pem
