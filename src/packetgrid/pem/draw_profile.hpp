// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <string>
#include <vector>

namespace packetgrid::pem {

/// Daily shape of hot-water use: 24 hourly rate multipliers, placed at the middle of each
/// hour and interpolated linearly (periodic over the day), rescaled to a mean of exactly 1
/// so a household's expected daily volume does not depend on the shape. Linear rather than
/// stepped, so the baseline has no jump at each full hour. The default (morning peak around 7-8 h,
/// evening peak around 19-20 h) is ours, drawn after the usual residential end-use shapes
/// (docs/pem.md, "Hot-water draws").
class DrawProfile {
  public:
    static std::vector<double> default_hourly();
    /// True for 24 finite values >= 0 with a positive sum: what the constructor takes.
    static bool is_valid_hourly(const std::vector<double>& hourly);

    /// `hourly` has 24 non-negative entries with a positive sum; `start_hour` is the time of
    /// day at t = 0 of the profile's clock.
    DrawProfile(const std::vector<double>& hourly, double start_hour);

    /// Rate multiplier at t_s seconds after the profile's t = 0.
    double multiplier(double t_s) const;
    /// Integral of the multiplier from 0 to t_s, seconds ("profile seconds"): a household
    /// with r events per day has r/86400 * cumulative(t) expected events by t.
    double cumulative(double t_s) const;

  private:
    // Integral of the rate from midnight of day 0 to an absolute time of day, seconds.
    double integral_from_midnight(double abs_s) const;

    std::array<double, 25>
        knot_{};  // rate at (k - 1/2) h, k = 0..24 (knot 0 = 23:30 of the day before)
    std::array<double, 25> cum_knot_{};  // integral from knot 0 to knot k, s
    double start_s_ = 0.0;
};

}  // namespace packetgrid::pem
