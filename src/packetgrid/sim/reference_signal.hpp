// SPDX-License-Identifier: MIT
#pragma once

// Sign convention: regulation power, consumption-positive MW (P_ref > 0 asks a VPP to
// consume more than its baseline).

#include <cstdint>
#include <string>
#include <vector>

#include "packetgrid/core/fields.hpp"

namespace packetgrid::sim {

/// A reference given in the scenario: breakpoints plus an optional regulation-like signal.
struct ReferenceOptions {
    /// [t_s, p_mw] rows with non-decreasing t_s, linearly interpolated and held after the
    /// last row (and before the first). Two rows at the same time make a step.
    std::vector<std::vector<double>> points;
    /// Amplitude bound of the regulation component, MW (0: none). It is a sum of sinusoids
    /// with periods log-spaced in [regulation_min_period_s, regulation_max_period_s], each
    /// with the same ramp rate and a phase drawn from the seed, scaled so |signal| <= the
    /// amplitude; it is active in [regulation_start_s, regulation_end_s).
    double regulation_mw = 0.0;
    double regulation_start_s = 0.0;
    double regulation_end_s = 0.0;
    double regulation_min_period_s = 120.0;
    double regulation_max_period_s = 900.0;

    template <class V>
    void visit(V& v) {
        v("points", points, {"[s, MW]", "breakpoints [t_s, p_mw], interpolated linearly"});
        v("regulation_mw", regulation_mw, {"MW", "amplitude bound of the regulation signal"});
        v("regulation_start_s", regulation_start_s, {"s", "regulation signal starts"});
        v("regulation_end_s", regulation_end_s, {"s", "regulation signal ends"});
        v("regulation_min_period_s", regulation_min_period_s, {"s", "shortest sinusoid period"});
        v("regulation_max_period_s", regulation_max_period_s, {"s", "longest sinusoid period"});
        v.rule("points", points, points_are_valid(points),
               "rows [t_s, p_mw] with t_s non-decreasing and |p_mw| < 1e6");
        PG_RULE(v, regulation_mw, regulation_mw >= 0.0 && regulation_mw < 1e6);
        PG_RULE(v, regulation_end_s, regulation_end_s >= regulation_start_s);
        PG_RULE(v, regulation_min_period_s,
                regulation_min_period_s >= 1e-3 && regulation_min_period_s <= 1e7);
        PG_RULE(
            v, regulation_max_period_s,
            regulation_max_period_s >= regulation_min_period_s && regulation_max_period_s <= 1e7);
    }
    bool is_valid(core::Refusal* why = nullptr) const { return core::check_rules(*this, why); }
    static bool points_are_valid(const std::vector<std::vector<double>>& points);
};

/// The reference as a function of time.
class ReferenceSignal {
  public:
    ReferenceSignal(const ReferenceOptions& options, std::uint64_t seed);
    double at(double t_s) const;
    /// Largest rate of change of the regulation component, MW/s.
    double regulation_max_ramp_mw_per_s() const;

  private:
    ReferenceOptions options_;
    std::vector<double> period_s_, amplitude_mw_, phase_;
};

}  // namespace packetgrid::sim
