// SPDX-License-Identifier: MIT
#include "packetgrid/pem/draw_profile.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::pem {

std::vector<double> DrawProfile::default_hourly() {
    return {0.25, 0.15, 0.10, 0.10, 0.15, 0.50, 1.60, 2.20, 1.90, 1.40, 1.10, 1.00,
            1.00, 0.90, 0.80, 0.80, 0.90, 1.20, 1.50, 1.70, 1.60, 1.40, 1.00, 0.50};
}

bool DrawProfile::is_valid_hourly(const std::vector<double>& hourly) {
    if (hourly.size() != 24) return false;
    for (double v : hourly)
        if (!(v >= 0.0) || !std::isfinite(v)) return false;
    return std::accumulate(hourly.begin(), hourly.end(), 0.0) > 0.0;
}

DrawProfile::DrawProfile(const std::vector<double>& hourly, double start_hour) {
    if (!is_valid_hourly(hourly))
        throw core::ConfigError(
            "draw profile: 24 hourly values >= 0 with a positive sum are needed");
    const double sum = std::accumulate(hourly.begin(), hourly.end(), 0.0);
    // Periodic linear interpolation through equally spaced knots integrates to the sum of
    // the knot values times the spacing, so the mean stays exactly 1 after this scaling.
    for (std::size_t k = 0; k < 25; ++k) knot_[k] = hourly[(k + 23) % 24] * 24.0 / sum;
    for (std::size_t k = 1; k < 25; ++k)
        cum_knot_[k] = cum_knot_[k - 1] + 1800.0 * (knot_[k - 1] + knot_[k]);
    start_s_ = start_hour * 3600.0;
}

double DrawProfile::multiplier(double t_s) const {
    const double tod = std::fmod(start_s_ + t_s, 86400.0);
    const double x = tod / 3600.0 + 0.5;  // position in knot units from knot 0
    const auto k = std::min<std::size_t>(static_cast<std::size_t>(x), 23);
    const double w = x - static_cast<double>(k);
    return knot_[k] * (1.0 - w) + knot_[k + 1] * w;
}

double DrawProfile::integral_from_midnight(double abs_s) const {
    const double days = std::floor(abs_s / 86400.0);
    const double tod = abs_s - days * 86400.0;
    const double x = tod / 3600.0 + 0.5;
    const auto k = std::min<std::size_t>(static_cast<std::size_t>(x), 23);
    const double w = x - static_cast<double>(k);
    const double partial = 3600.0 * w * (knot_[k] + 0.5 * w * (knot_[k + 1] - knot_[k]));
    // Knot 0 sits half an hour before midnight: subtract that half hour's integral.
    const double before_midnight = 3600.0 * 0.5 * (knot_[0] + 0.25 * (knot_[1] - knot_[0]));
    return days * 86400.0 + cum_knot_[k] + partial - before_midnight;
}

double DrawProfile::cumulative(double t_s) const {
    return integral_from_midnight(start_s_ + t_s) - integral_from_midnight(start_s_);
}

}  // namespace packetgrid::pem
