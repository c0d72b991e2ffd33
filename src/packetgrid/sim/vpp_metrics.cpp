// SPDX-License-Identifier: MIT
#include "packetgrid/sim/vpp_metrics.hpp"

#include <algorithm>
#include <cmath>

namespace packetgrid::sim {

namespace {
constexpr double kSocSaturationBand = 0.01;
constexpr double kShortfallFraction = 0.10;
constexpr double kShortfallHoldS = 60.0;
constexpr double kShortfallNoiseFraction = 0.02;
}  // namespace

void VppMetrics::add(const pem::VirtualBatteryReport& r, double t_end_s) {
    if (periods_ == 0) {
        soc_start_ = r.soc;
        e_start_mwh_ = r.e_mwh;
    }
    ++periods_;
    const double err = r.p_mw - r.p_ref_mw;
    sq_error_ += err * err;
    abs_error_ += std::abs(err);
    max_abs_error_ = std::max(max_abs_error_, std::abs(err));
    soc_min_ = std::min(soc_min_, r.soc);
    soc_max_ = std::max(soc_max_, r.soc);
    soc_end_ = r.soc;
    e_end_mwh_ = r.e_mwh;
    e_capacity_mwh_ = r.e_capacity_mwh;
    ref_max_mw_ = std::max(ref_max_mw_, r.p_ref_mw);
    ref_min_mw_ = std::min(ref_min_mw_, r.p_ref_mw);
    p_ch_max_min_mw_ = std::min(p_ch_max_min_mw_, r.p_ch_max_mw);
    p_dis_max_min_mw_ = std::min(p_dis_max_min_mw_, r.p_dis_max_mw);
    if (r.p_ref_mw > 0 && r.p_ch_max_mw > 0)
        ref_peak_ch_fraction_ = std::max(ref_peak_ch_fraction_, r.p_ref_mw / r.p_ch_max_mw);
    if (r.p_ref_mw < 0 && r.p_dis_max_mw > 0)
        ref_peak_dis_fraction_ = std::max(ref_peak_dis_fraction_, -r.p_ref_mw / r.p_dis_max_mw);
    const bool inside = r.p_ref_mw <= r.p_ch_max_mw && -r.p_ref_mw <= r.p_dis_max_mw;
    if (!inside) ++ref_outside_limits_;
    qos_violations_ += r.qos_violations;
    draw_excursions_ += r.draw_excursions;
    optout_events_ += r.optout_events;
    optout_device_periods_ += static_cast<double>(r.opted_out);
    requests_ += r.requests;
    grants_ += r.grants;

    // A shortfall delivers less than asked, in the reference's direction (an overshoot is
    // not one), by more than 10 % of |P_ref| and more than the tracking noise of a small
    // reference: 2 % of the limit in that direction (0.1 MW on a 5 MW offer).
    const double limit_mw = r.p_ref_mw >= 0.0 ? r.p_ch_max_mw : r.p_dis_max_mw;
    const double short_mw = r.p_ref_mw >= 0.0 ? r.p_ref_mw - r.p_mw : r.p_mw - r.p_ref_mw;
    const double noise_mw = kShortfallNoiseFraction * limit_mw;
    const bool short_now =
        inside && short_mw > kShortfallFraction * std::abs(r.p_ref_mw) && short_mw > noise_mw;
    // A fleet whose power still moves towards its reference (a step it answers at its ramp,
    // a climbing reference it follows at its ramp) is not saturated: the clock restarts
    // whenever the power has moved that way by more than the noise since it last did.
    const double toward_mw = r.p_ref_mw >= 0.0 ? r.p_mw : -r.p_mw;
    if (!short_now) {
        shortfall_s_ = 0.0;
    } else {
        if (shortfall_s_ == 0.0 || toward_mw > shortfall_mark_mw_ + noise_mw) {
            shortfall_mark_mw_ = toward_mw;
            shortfall_s_ = 0.0;
        }
        shortfall_s_ += dt_s_;
    }
    const bool soc_at_bound = r.soc <= kSocSaturationBand || r.soc >= 1.0 - kSocSaturationBand;
    if (!first_saturation_s_ && (soc_at_bound || shortfall_s_ > kShortfallHoldS))
        first_saturation_s_ = t_end_s;
}

double VppMetrics::tracking_rmse_mw() const {
    return periods_ > 0 ? std::sqrt(sq_error_ / static_cast<double>(periods_)) : 0.0;
}

nlohmann::ordered_json VppMetrics::to_json() const {
    nlohmann::ordered_json j;
    const double n = static_cast<double>(std::max<std::int64_t>(periods_, 1));
    j["saturated"] = first_saturation_s_.has_value();
    j["first_saturation_s"] = first_saturation_s_ ? nlohmann::ordered_json(*first_saturation_s_)
                                                  : nlohmann::ordered_json(nullptr);
    j["soc_min"] = soc_min_;
    j["soc_max"] = soc_max_;
    j["soc_start"] = soc_start_;
    j["soc_end"] = soc_end_;
    j["energy_mwh"] = e_capacity_mwh_;
    j["energy_start_mwh"] = e_start_mwh_;
    j["energy_end_mwh"] = e_end_mwh_;
    j["tracking_rmse_mw"] = tracking_rmse_mw();
    j["tracking_mae_mw"] = abs_error_ / n;
    j["tracking_max_abs_error_mw"] = max_abs_error_;
    j["p_ref_max_mw"] = ref_max_mw_;
    j["p_ref_min_mw"] = ref_min_mw_;
    j["p_ch_max_min_mw"] = p_ch_max_min_mw_;
    j["p_dis_max_min_mw"] = p_dis_max_min_mw_;
    j["p_ref_peak_fraction_of_ch_limit"] = ref_peak_ch_fraction_;
    j["p_ref_peak_fraction_of_dis_limit"] = ref_peak_dis_fraction_;
    j["p_ref_outside_limits_periods"] = ref_outside_limits_;
    j["qos_violations"] = qos_violations_;
    j["draw_excursions"] = draw_excursions_;
    j["optout_events"] = optout_events_;
    j["optout_fraction"] =
        devices_ > 0 ? optout_device_periods_ / (n * static_cast<double>(devices_)) : 0.0;
    j["requests"] = requests_;
    j["grants"] = grants_;
    j["grant_fraction"] =
        requests_ > 0 ? static_cast<double>(grants_) / static_cast<double>(requests_) : 0.0;
    return j;
}

}  // namespace packetgrid::sim
