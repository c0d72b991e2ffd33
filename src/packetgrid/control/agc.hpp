// SPDX-License-Identifier: MIT
#pragma once

// Automatic generation control of one area (docs/grid.md, "AGC").
//
// Sign conventions: ACE = dP_tie + B df (MW, B > 0 in MW/Hz); the AGC command and every
// participant's share are generation-positive deviations from schedule. A VPP is told
// P_ref = -share (consumption-positive), so after a load drop (ACE > 0, command < 0) the
// VPPs charge.

#include <cmath>
#include <string>
#include <vector>

#include "packetgrid/core/fields.hpp"

namespace packetgrid::control {

struct AgcParticipant {
    /// A machine or VPP name.
    std::string unit;
    /// Priority tier: tier 1 is dispatched first, later tiers take what it cannot.
    int tier = 1;
    /// Participation factor within its tier (renormalized over the available units).
    double factor = 1.0;
    /// Largest change of its set-point, MW/s; 0 takes the unit's own (the case's RAMP_AGC
    /// for a machine, the reported ramp limits for a VPP).
    double ramp_mw_per_s = 0.0;

    template <class V>
    void visit(V& v) {
        v("unit", unit, {"", "a machine or VPP name"});
        v("tier", tier, {"", "priority tier, 1 first"});
        v("factor", factor, {"", "participation factor within its tier"});
        v("ramp_mw_per_s", ramp_mw_per_s, {"MW/s", "set-point ramp limit (0: the unit's own)"});
        PG_RULE(v, unit, !unit.empty());
        PG_RULE(v, tier, tier >= 1 && tier <= 9);
        PG_RULE(v, factor, factor > 0.0 && factor <= 1e3);
        PG_RULE(v, ramp_mw_per_s, ramp_mw_per_s >= 0.0 && ramp_mw_per_s <= 1e6);
    }
    bool is_valid(core::Refusal* why = nullptr) const { return core::check_rules(*this, why); }
};

struct AreaAgcOptions {
    std::string area;
    /// Integral gain on ACE, 1/s: z <- z - ki T ACE. With tie-line bias the closed loop
    /// settles with a time constant near 1/ki (ACE -> 0 in 1-3 min at the default).
    double ki_per_s = 0.02;
    /// Proportional gain on ACE (dimensionless), 0 = pure integral.
    double kp = 0.0;
    /// Frequency bias B, MW/Hz; 0 uses the area's natural response beta.
    double bias_mw_per_hz = 0.0;
    std::vector<AgcParticipant> participants;

    /// The keys of an [[agc.area]] table (its participants are tables of their own).
    template <class V>
    void visit(V& v) {
        v("name", area, {"", "the area's name"});
        v("ki_per_s", ki_per_s, {"1/s", "integral gain on ACE"});
        v("kp", kp, {"", "proportional gain on ACE"});
        v("bias_mw_per_hz", bias_mw_per_hz, {"MW/Hz", "frequency bias B (0: natural beta)"});
        v.rule("name", area, !area.empty(), "!area.empty()");
        PG_RULE(v, ki_per_s, ki_per_s >= 0.0 && ki_per_s <= 1.0);
        PG_RULE(v, kp, kp >= 0.0 && kp <= 10.0);
        PG_RULE(v, bias_mw_per_hz, bias_mw_per_hz >= 0.0 && bias_mw_per_hz <= 1e7);
    }
    bool is_valid(core::Refusal* why = nullptr) const;
};

/// What the AGC needs to know of a participant each cycle (generation-positive MW,
/// deviations from its schedule).
struct ParticipantState {
    double previous_mw = 0.0;  ///< its share last cycle
    double lower_mw = 0.0;     ///< lowest deviation it can take now (power, SoC limits)
    double upper_mw = 0.0;     ///< highest
    double ramp_mw_per_s = 0.0;
};

/// A participant that reached or left a limit: what the renormalization log records.
struct AgcLimitEvent {
    int participant = 0;
    bool saturated = false;  ///< true: reached a limit; false: available again
    double share_mw = 0.0;
};

class AreaAgc {
  public:
    AreaAgc(AreaAgcOptions options, double period_s);

    /// One AGC cycle. Updates the integrator with anti-windup on the participants' total
    /// range, then splits the command tier by tier: within a tier by participation factors,
    /// renormalized (water-filling) over units not at a power, SoC or ramp limit; what a tier
    /// cannot take passes to the next. Writes each participant's share into `share_mw`.
    void update(double ace_mw,
                const std::vector<ParticipantState>& states,
                std::vector<double>& share_mw,
                std::vector<AgcLimitEvent>* events);

    double integrator_mw() const { return z_mw_; }
    double command_mw() const { return command_mw_; }
    void reset_integrator(double z_mw) { z_mw_ = z_mw; }
    const AreaAgcOptions& options() const { return options_; }

  private:
    AreaAgcOptions options_;
    double period_s_;
    double z_mw_ = 0.0;
    double command_mw_ = 0.0;
    std::vector<bool> limited_;
};

/// Splits `demand` over units with factors `alpha` and ranges [lo, hi] so that the shares
/// sum to demand clamped to [sum lo, sum hi], each inside its range and, among units not at
/// a bound, proportional to alpha. Returns the shares.
std::vector<double> water_fill(double demand,
                               const std::vector<double>& alpha,
                               const std::vector<double>& lo,
                               const std::vector<double>& hi);

}  // namespace packetgrid::control
