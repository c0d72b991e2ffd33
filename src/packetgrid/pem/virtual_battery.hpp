// SPDX-License-Identifier: MIT
#pragma once

// Sign convention: consumption-positive MW. p_mw is the VPP's regulation power, its
// deviation from its baseline (docs/design.md, "Signs"); p_total_mw = p_base_mw + p_mw.

#include <cstdint>

namespace packetgrid::pem {

/// What a VPP reports upward each period: the "virtual battery" that AGC and the MPC of the
/// paper's Eq. (1) consume (S, its bounds, P_ch and P_dis limits, ramp limits).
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
};

}  // namespace packetgrid::pem
