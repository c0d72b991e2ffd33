// SPDX-License-Identifier: MIT
#pragma once

#include <algorithm>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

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
    /// summary.json's `vpp.<name>` figures (figures()), then the sums over the run of the
    /// report's fields that ask for one (pem::ReportFieldInfo::summary).
    nlohmann::ordered_json to_json() const;

    /// Its figures: `f(key, unit, doc, value)` each, in summary.json's order.
    template <class F>
    void figures(F&& f) const;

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
    // The report's fields summed up by their field list.
    struct FieldSums {
        struct Sum {
            std::string key;  // <field>_<how>
            const char* unit;
            std::string doc;
            pem::ReportFieldInfo::Summary how;
            double value;
        };
        std::vector<Sum> sums;
        FieldSums();
        void add(const pem::VirtualBatteryReport& r, std::int64_t periods);
        template <class F>
        void write_each(F& f, std::int64_t periods) const {
            const double n = static_cast<double>(std::max<std::int64_t>(periods, 1));
            for (const Sum& s : sums)
                f(s.key.c_str(), s.unit, s.doc.c_str(),
                  nlohmann::ordered_json(s.how == pem::ReportFieldInfo::Summary::kMean ? s.value / n
                                                                                       : s.value));
        }
    };
    FieldSums field_sums_;
};

template <class F>
void VppMetrics::figures(F&& f) const {
    using json = nlohmann::ordered_json;
    const double n = static_cast<double>(std::max<std::int64_t>(periods_, 1));
    f("saturated", "", "whether it saturated (docs/design.md, \"Saturation\")",
      json(first_saturation_s_.has_value()));
    f("first_saturation_s", "s", "when it first saturated (null: never)",
      first_saturation_s_ ? json(*first_saturation_s_) : json(nullptr));
    f("soc_min", "", "lowest state of charge", json(soc_min_));
    f("soc_max", "", "highest state of charge", json(soc_max_));
    f("soc_start", "", "state of charge at t = 0", json(soc_start_));
    f("soc_end", "", "state of charge at the end", json(soc_end_));
    f("energy_mwh", "MWh", "energy capacity (the last period's)", json(e_capacity_mwh_));
    f("energy_start_mwh", "MWh", "energy at t = 0", json(e_start_mwh_));
    f("energy_end_mwh", "MWh", "energy at the end", json(e_end_mwh_));
    f("tracking_rmse_mw", "MW", "RMS of P - P_ref over the periods", json(tracking_rmse_mw()));
    f("tracking_mae_mw", "MW", "mean |P - P_ref|", json(abs_error_ / n));
    f("tracking_max_abs_error_mw", "MW", "largest |P - P_ref|", json(max_abs_error_));
    f("p_ref_max_mw", "MW", "highest reference", json(ref_max_mw_));
    f("p_ref_min_mw", "MW", "lowest reference", json(ref_min_mw_));
    f("p_ch_max_min_mw", "MW", "lowest reported charge limit", json(p_ch_max_min_mw_));
    f("p_dis_max_min_mw", "MW", "lowest reported discharge limit", json(p_dis_max_min_mw_));
    f("p_ref_peak_fraction_of_ch_limit", "", "largest P_ref / P_ch,max",
      json(ref_peak_ch_fraction_));
    f("p_ref_peak_fraction_of_dis_limit", "", "largest -P_ref / P_dis,max",
      json(ref_peak_dis_fraction_));
    f("p_ref_outside_limits_periods", "", "periods with P_ref beyond a reported limit",
      json(ref_outside_limits_));
    f("qos_violations", "", "quality-of-service violations", json(qos_violations_));
    f("draw_excursions", "", "water draws past a band", json(draw_excursions_));
    f("optout_events", "", "opt-outs that began", json(optout_events_));
    f("optout_fraction", "", "mean share of devices opted out",
      json(devices_ > 0 ? optout_device_periods_ / (n * static_cast<double>(devices_)) : 0.0));
    f("requests", "", "requests decided", json(requests_));
    f("grants", "", "requests granted", json(grants_));
    f("grant_fraction", "", "grants / requests",
      json(requests_ > 0 ? static_cast<double>(grants_) / static_cast<double>(requests_) : 0.0));
    field_sums_.write_each(f, periods_);
}

}  // namespace packetgrid::sim
