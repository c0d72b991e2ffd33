// SPDX-License-Identifier: MIT
#pragma once

// Sign convention: consumption-positive MW. p_mw is the VPP's regulation power, its
// deviation from its baseline (docs/design.md, "Signs"); p_total_mw = p_base_mw + p_mw.

#include <cstdint>

namespace packetgrid::pem {

/// Where one of the report's fields goes besides the grid protocol, the Python front and
/// the field description the dashboard reads, which carry every field.
struct ReportFieldInfo {
    const char* unit = "";  ///< "MW", "MWh", "MW/s"; "" for counts and fractions
    const char* doc = "";   ///< one line: what it is
    /// Decimals of its timeseries column `vpp_<name>_<key>`; kCount for a count written as
    /// an integer, kNotRecorded to leave it out of timeseries.csv.
    int timeseries_decimals = kNotRecorded;
    /// Whether the engine's live sample carries it (the dashboard's plots of a VPP).
    bool live = false;
    /// How summary.json sums it up over the run, as `vpp.<name>.<key>_<how>` (kNone: its
    /// figures are VppMetrics's own, written under names of their own).
    enum class Summary { kNone, kMean, kMin, kMax, kSum };
    Summary summary = Summary::kNone;

    static constexpr int kCount = -1;
    static constexpr int kNotRecorded = -2;
};

/// What a VPP reports upward each period: the "virtual battery" that AGC and the MPC of the
/// paper's Eq. (1) consume (S, its bounds, P_ch and P_dis limits, ramp limits).
///
/// Its fields are listed once, in fields(): the grid protocol, the timeseries columns (in
/// this order), the live sample, summary.json's sums, the Python Report and the dashboard's
/// field description all come from that list, so a new field is one line there and its
/// computation (pem::fleet_report, GridBatteryVpp).
struct VirtualBatteryReport {
    double p_mw = 0.0;              ///< regulation power over the last period, P - P_base
    double p_ref_mw = 0.0;          ///< the reference it was asked to follow over that period
    double p_total_mw = 0.0;        ///< metered power P
    double p_base_mw = 0.0;         ///< baseline the target was built on: P_target = P_base + P_ref
    double e_mwh = 0.0;             ///< energy state S above the band floors
    double e_capacity_mwh = 0.0;    ///< S at the band ceilings
    double soc = 0.0;               ///< S / capacity
    double p_ch_max_mw = 0.0;       ///< largest sustainable regulation power up (charge), >= 0
    double p_dis_max_mw = 0.0;      ///< largest sustainable regulation power down, >= 0
    double ramp_ch_mw_per_s = 0.0;  ///< how fast the power can rise (request arrivals)
    double ramp_dis_mw_per_s = 0.0;  ///< how fast it can fall (expiries, discharge requests)
    std::int64_t requests = 0;       ///< requests decided in the last period
    std::int64_t grants = 0;
    std::int64_t devices_on = 0;
    std::int64_t opted_out = 0;
    std::int64_t optout_events = 0;
    std::int64_t qos_violations = 0;
    std::int64_t draw_excursions = 0;

    /// Every field: `f(key, &VirtualBatteryReport::field, ReportFieldInfo)`, in the order of
    /// the timeseries columns.
    template <class F>
    static void fields(F&& f) {
        using R = VirtualBatteryReport;
        using Info = ReportFieldInfo;
        constexpr int kCount = Info::kCount;
        f("p_mw", &R::p_mw, Info{"MW", "regulation power over the period, P - P_base", 6, true});
        f("p_ref_mw", &R::p_ref_mw, Info{"MW", "the reference it followed", 6, true});
        f("p_base_mw", &R::p_base_mw, Info{"MW", "baseline P_base", 6, true});
        f("p_total_mw", &R::p_total_mw, Info{"MW", "metered power P", 6});
        f("soc", &R::soc, Info{"", "S / capacity", 6, true});
        f("e_mwh", &R::e_mwh, Info{"MWh", "energy state S above the band floors", 6, true});
        f("e_capacity_mwh", &R::e_capacity_mwh,
          Info{"MWh", "S at the band ceilings", Info::kNotRecorded, true});
        f("p_ch_max_mw", &R::p_ch_max_mw,
          Info{"MW", "sustainable regulation power up (charge)", 6, true});
        f("p_dis_max_mw", &R::p_dis_max_mw,
          Info{"MW", "sustainable regulation power down (discharge)", 6, true});
        f("ramp_ch_mw_per_s", &R::ramp_ch_mw_per_s, Info{"MW/s", "how fast P can rise", 6});
        f("ramp_dis_mw_per_s", &R::ramp_dis_mw_per_s, Info{"MW/s", "how fast P can fall", 6});
        f("requests", &R::requests, Info{"", "requests decided in the period", kCount});
        f("grants", &R::grants, Info{"", "requests granted", kCount});
        f("devices_on", &R::devices_on, Info{"", "devices drawing (charging) power", kCount});
        f("opted_out", &R::opted_out, Info{"", "devices opted out", kCount});
        f("optout_events", &R::optout_events, Info{"", "opt-outs that began", kCount});
        f("qos_violations", &R::qos_violations, Info{"", "quality-of-service violations", kCount});
        f("draw_excursions", &R::draw_excursions, Info{"", "water draws past a band"});
    }
};

}  // namespace packetgrid::pem
