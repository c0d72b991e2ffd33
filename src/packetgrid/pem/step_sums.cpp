// SPDX-License-Identifier: MIT
#include "packetgrid/pem/step_sums.hpp"

#include "packetgrid/pem/fleet.hpp"

namespace packetgrid::pem {

namespace {
// One device's terms (doubles, each rounded as it is added) or another sum (integers): the
// same field-by-field addition.
template <class Terms>
void add_fields(StepSums& s, const Terms& d) {
    s.p_w += d.p_w;
    s.p_base_w += d.p_base_w;
    s.e_j += d.e_j;
    s.p_on_w += d.p_on_w;
    s.p_max_w += d.p_max_w;
    s.p_min_w += d.p_min_w;
    s.ramp_up_w_per_s += d.ramp_up_w_per_s;
    s.ramp_down_w_per_s += d.ramp_down_w_per_s;
    s.grid_in_j += d.grid_in_j;
    s.standby_j += d.standby_j;
    s.draw_j += d.draw_j;
    s.conversion_j += d.conversion_j;
    s.devices_on = wrapping_add(s.devices_on, d.devices_on);
    s.opted_out = wrapping_add(s.opted_out, d.opted_out);
    s.optout_events = wrapping_add(s.optout_events, d.optout_events);
    s.expiries = wrapping_add(s.expiries, d.expiries);
    s.qos_violations = wrapping_add(s.qos_violations, d.qos_violations);
    s.draw_excursions = wrapping_add(s.draw_excursions, d.draw_excursions);
}
}  // namespace

void StepSums::add(const StepTerms& device) {
    add_fields(*this, device);
}

void StepSums::add(const StepSums& other) {
    add_fields(*this, other);
}

void set_stats_from_sums(const StepSums& t, FleetStepStats* stats) {
    stats->p_mw = t.p_w.mega();
    stats->p_base_mw = t.p_base_w.mega();
    stats->e_mwh = t.e_j.mwh();
    stats->p_on_mw = t.p_on_w.mega();
    stats->p_max_mw = t.p_max_w.mega();
    stats->p_min_mw = t.p_min_w.mega();
    stats->ramp_up_mw_per_s = t.ramp_up_w_per_s.mega();
    stats->ramp_down_mw_per_s = t.ramp_down_w_per_s.mega();
    stats->devices_on = t.devices_on;
    stats->opted_out = t.opted_out;
    stats->optout_events = t.optout_events;
    stats->expiries = t.expiries;
    stats->qos_violations = t.qos_violations;
    stats->draw_excursions = t.draw_excursions;
}

}  // namespace packetgrid::pem
