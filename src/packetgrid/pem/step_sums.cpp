// SPDX-License-Identifier: MIT
#include "packetgrid/pem/step_sums.hpp"

#include "packetgrid/pem/fleet.hpp"

namespace packetgrid::pem {

void StepSums::add(const StepSums& o) {
    p_w += o.p_w;
    p_base_w += o.p_base_w;
    e_j += o.e_j;
    p_on_w += o.p_on_w;
    p_max_w += o.p_max_w;
    p_min_w += o.p_min_w;
    ramp_up_w_per_s += o.ramp_up_w_per_s;
    ramp_down_w_per_s += o.ramp_down_w_per_s;
    grid_in_j += o.grid_in_j;
    standby_j += o.standby_j;
    draw_j += o.draw_j;
    conversion_j += o.conversion_j;
    devices_on += o.devices_on;
    opted_out += o.opted_out;
    optout_events += o.optout_events;
    expiries += o.expiries;
    qos_violations += o.qos_violations;
    draw_excursions += o.draw_excursions;
}

void OrderedFleetSum::add_device(bool battery, const StepSums& device) {
    if (in_block_ > 0 && (battery != block_battery_ || in_block_ == kFleetBlockDevices)) {
        total_.add(block_);
        block_ = {};
        in_block_ = 0;
    }
    block_battery_ = battery;
    block_.add(device);
    ++in_block_;
}

void OrderedFleetSum::add_block(const StepSums& block) {
    total_.add(block);
}

StepSums OrderedFleetSum::total() const {
    StepSums t = total_;
    if (in_block_ > 0) t.add(block_);
    return t;
}

void set_stats_from_sums(const StepSums& t, FleetStepStats* stats) {
    stats->p_mw = t.p_w * 1e-6;
    stats->p_base_mw = t.p_base_w * 1e-6;
    stats->e_mwh = t.e_j / 3.6e9;
    stats->p_on_mw = t.p_on_w * 1e-6;
    stats->p_max_mw = t.p_max_w * 1e-6;
    stats->p_min_mw = t.p_min_w * 1e-6;
    stats->ramp_up_mw_per_s = t.ramp_up_w_per_s * 1e-6;
    stats->ramp_down_mw_per_s = t.ramp_down_w_per_s * 1e-6;
    stats->devices_on = t.devices_on;
    stats->opted_out = t.opted_out;
    stats->optout_events = t.optout_events;
    stats->expiries = t.expiries;
    stats->qos_violations = t.qos_violations;
    stats->draw_excursions = t.draw_excursions;
}

}  // namespace packetgrid::pem
