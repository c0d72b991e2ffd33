// SPDX-License-Identifier: MIT
#include "packetgrid/pem/fleet_vpp.hpp"

#include <algorithm>

#include "packetgrid/core/options.hpp"

namespace packetgrid::pem {

FleetVpp::FleetVpp(const FleetVppOptions& options, std::uint64_t seed, core::ThreadPool* pool)
    : options_(core::require_valid(options, "vpp")),
      fleet_(options.fleet, seed, pool),
      coordinator_(options.coordinator, seed, fleet_.packet_steps(), fleet_.device_step_s()) {}

void FleetVpp::burn_in_until(std::int64_t steps_done) {
    while (fleet_.steps_done() < std::min(steps_done, fleet_.burn_in_steps()))
        decide_and_advance(0.0, options_.burn_in == BurnInMode::kUncoordinated);
}

const VirtualBatteryReport& FleetVpp::step(double p_ref_mw) {
    decide_and_advance(p_ref_mw, false);
    return report_;
}

void FleetVpp::decide_and_advance(double p_ref_mw, bool grant_all) {
    const FleetStepStats before = fleet_.last_stats();
    const auto requests = fleet_.requests();
    granted_.assign(requests.size(), 0);
    DecisionInput in =
        period_input(static_cast<std::uint64_t>(fleet_.steps_done()), before, p_ref_mw);
    in.grant_all = grant_all;
    const DecisionResult d = coordinator_.decide(in, requests, granted_);
    fleet_.apply_grants(granted_);
    report_ = fleet_report(before, fleet_.advance(), p_ref_mw, options_.offer_mw, d.requests,
                           d.grants, coordinator_.peak_expiry_mw_per_s());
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
