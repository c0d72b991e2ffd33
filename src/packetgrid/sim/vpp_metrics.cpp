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
    field_sums_.add(r, periods_);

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
    figures([&](const char* key, const char*, const char*, nlohmann::ordered_json value) {
        j[key] = std::move(value);
    });
    return j;
}

VppMetrics::FieldSums::FieldSums() {
    using Summary = pem::ReportFieldInfo::Summary;
    pem::VirtualBatteryReport::fields([&](const char* key, auto, const pem::ReportFieldInfo& info) {
        if (info.summary == Summary::kNone) return;
        const char* how = info.summary == Summary::kMean  ? "mean"
                          : info.summary == Summary::kMin ? "min"
                          : info.summary == Summary::kMax ? "max"
                                                          : "sum";
        sums.push_back({std::string(key) + "_" + how, info.unit,
                        std::string(how) + " over the run of: " + info.doc, info.summary, 0.0});
    });
}

void VppMetrics::FieldSums::add(const pem::VirtualBatteryReport& r, std::int64_t periods) {
    using Summary = pem::ReportFieldInfo::Summary;
    std::size_t i = 0;
    pem::VirtualBatteryReport::fields(
        [&](const char*, auto member, const pem::ReportFieldInfo& info) {
            if (info.summary == Summary::kNone) return;
            Sum& s = sums[i++];
            const double x = static_cast<double>(r.*member);
            if (info.summary == Summary::kMin) s.value = periods == 1 ? x : std::min(s.value, x);
            if (info.summary == Summary::kMax) s.value = periods == 1 ? x : std::max(s.value, x);
            if (info.summary == Summary::kSum || info.summary == Summary::kMean) s.value += x;
        });
}

}  // namespace packetgrid::sim
