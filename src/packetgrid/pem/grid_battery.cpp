// SPDX-License-Identifier: MIT
#include "packetgrid/pem/grid_battery.hpp"

#include <algorithm>
#include <cmath>

#include "packetgrid/core/options.hpp"

namespace packetgrid::pem {

namespace {
// Energy below which a battery counts as full or empty, MWh (rounding of the SoC sum).
constexpr double kEnergyEpsMwh = 1e-9;
}  // namespace

bool GridBatteryOptions::is_valid(core::Refusal* why) const {
    if (!core::check_rules(*this, why)) return false;
    PG_CHECK_OPTION(why, step_s, step_s > 0.0 && std::isfinite(step_s));
    return true;
}

GridBatteryVpp::GridBatteryVpp(const GridBatteryOptions& options)
    : options_(core::require_valid(options, "battery")) {
    e_mwh_ = (options_.soc_initial - options_.soc_min) * options_.capacity_mwh;
    fill_report();
}

const VirtualBatteryReport& GridBatteryVpp::step(double p_ref_mw) {
    const auto& o = options_;
    const double dt_h = o.step_s / 3600.0;
    const double e_max = (o.soc_max - o.soc_min) * o.capacity_mwh;
    const double target = std::clamp(p_ref_mw, -o.power_mw, o.power_mw);
    const double max_change = o.ramp_mw_per_s * o.step_s;
    double p = p_mw_ + std::clamp(target - p_mw_, -max_change, max_change);
    // Hard saturation (Eq. (1) SoC bounds): at most the room left, exactly to the edge.
    if (p > 0.0) {
        const double room = e_max - e_mwh_;
        if (o.eta_ch * p * dt_h >= room) {
            p = room / (o.eta_ch * dt_h);
            e_mwh_ = e_max;
        } else {
            e_mwh_ += o.eta_ch * p * dt_h;
        }
    } else if (p < 0.0) {
        if (-p * dt_h / o.eta_dis >= e_mwh_) {
            p = -e_mwh_ * o.eta_dis / dt_h;
            e_mwh_ = 0.0;
        } else {
            e_mwh_ += p * dt_h / o.eta_dis;
        }
    }
    // The converter's state after a saturating step is what it could deliver: it ramps on
    // from there, not from the reference it could not follow.
    p_mw_ = (e_mwh_ >= e_max && p > 0.0) || (e_mwh_ <= 0.0 && p < 0.0) ? 0.0 : p;
    report_.p_mw = p;
    report_.p_ref_mw = p_ref_mw;
    fill_report();
    return report_;
}

void GridBatteryVpp::fill_report() {
    const auto& o = options_;
    const double e_max = (o.soc_max - o.soc_min) * o.capacity_mwh;
    report_.p_total_mw = report_.p_mw;
    report_.p_base_mw = 0.0;
    report_.e_mwh = e_mwh_;
    report_.e_capacity_mwh = e_max;
    report_.soc = e_mwh_ / e_max;
    report_.p_ch_max_mw = e_max - e_mwh_ > kEnergyEpsMwh ? o.power_mw : 0.0;
    report_.p_dis_max_mw = e_mwh_ > kEnergyEpsMwh ? o.power_mw : 0.0;
    report_.ramp_ch_mw_per_s = o.ramp_mw_per_s;
    report_.ramp_dis_mw_per_s = o.ramp_mw_per_s;
}

}  // namespace packetgrid::pem
