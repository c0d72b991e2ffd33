// SPDX-License-Identifier: MIT
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>

#include "packetgrid/pem/virtual_battery.hpp"

namespace packetgrid::sim {

/// The figures a person compares VPP runs by, accumulated one period at a time.
///
/// Saturation (docs/design.md, "Saturation") is SoC within 1 % of a bound, or a shortfall of more
/// than 10 % of |P_ref| lasting over 60 s, while the power does not move towards the reference
/// by more than the noise, and P_ref lies inside the reported limits.
class VppMetrics {
  public:
    /// `devices` is the fleet size (for the opt-out fraction); dt_s the period length.
    VppMetrics(std::int64_t devices, double dt_s) : devices_(devices), dt_s_(dt_s) {}

    void add(const pem::VirtualBatteryReport& r, double t_end_s);
    nlohmann::ordered_json to_json() const;

    double tracking_rmse_mw() const;
    /// When the VPP first saturated (docs/design.md, "Saturation"), if it has.
    std::optional<double> first_saturation_s() const { return first_saturation_s_; }
    std::int64_t qos_violations() const { return qos_violations_; }

  private:
    std::int64_t devices_;
    double dt_s_;
    std::int64_t periods_ = 0;
    double sq_error_ = 0.0, abs_error_ = 0.0, max_abs_error_ = 0.0;
    double soc_min_ = 1e300, soc_max_ = -1e300, soc_start_ = 0.0, soc_end_ = 0.0;
    double e_capacity_mwh_ = 0.0, e_start_mwh_ = 0.0, e_end_mwh_ = 0.0;
    double ref_peak_ch_fraction_ = 0.0, ref_peak_dis_fraction_ = 0.0;
    double ref_max_mw_ = -1e300, ref_min_mw_ = 1e300;
    double p_ch_max_min_mw_ = 1e300, p_dis_max_min_mw_ = 1e300;
    std::int64_t ref_outside_limits_ = 0;
    std::int64_t qos_violations_ = 0, draw_excursions_ = 0, optout_events_ = 0;
    double optout_device_periods_ = 0.0;
    std::int64_t requests_ = 0, grants_ = 0;
    double shortfall_s_ = 0.0, shortfall_mark_mw_ = 0.0;
    std::optional<double> first_saturation_s_;
};

}  // namespace packetgrid::sim
