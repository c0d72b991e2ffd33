// SPDX-License-Identifier: MIT
#include "packetgrid/sim/reference_signal.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "packetgrid/core/rng.hpp"

namespace packetgrid::sim {

namespace {
constexpr int kRegulationComponents = 6;
constexpr double kTaperS = 60.0;
}  // namespace

bool ReferenceOptions::points_are_valid(const std::vector<std::vector<double>>& points) {
    double last_t = -INFINITY;
    for (const auto& row : points) {
        if (row.size() != 2 || !(row[0] >= last_t) || !(std::abs(row[1]) < 1e6)) return false;
        last_t = row[0];
    }
    return true;
}

ReferenceSignal::ReferenceSignal(const ReferenceOptions& options, std::uint64_t seed)
    : options_(options) {
    core::require_valid(options, "reference");
    core::RandomStream rng(seed, 0, 0, core::RngPurpose::kReference);
    double sum = 0.0;
    for (int k = 0; k < kRegulationComponents; ++k) {
        const double frac = k / double(kRegulationComponents - 1);
        const double period =
            options.regulation_min_period_s *
            std::pow(options.regulation_max_period_s / options.regulation_min_period_s, frac);
        period_s_.push_back(period);
        amplitude_mw_.push_back(period);  // equal ramp rate per component
        phase_.push_back(2.0 * std::numbers::pi * rng.uniform());
        sum += period;
    }
    for (double& a : amplitude_mw_) a *= options.regulation_mw / sum;
}

double ReferenceSignal::at(double t_s) const {
    double p = 0.0;
    const auto& pts = options_.points;
    if (!pts.empty()) {
        if (t_s < pts.front()[0]) {
            p = pts.front()[1];
        } else if (t_s >= pts.back()[0]) {
            p = pts.back()[1];
        } else {
            for (std::size_t i = 1; i < pts.size(); ++i) {
                if (t_s < pts[i][0]) {
                    const double t0 = pts[i - 1][0], t1 = pts[i][0];
                    const double w = (t_s - t0) / (t1 - t0);
                    p = pts[i - 1][1] + w * (pts[i][1] - pts[i - 1][1]);
                    break;
                }
            }
        }
    }
    if (options_.regulation_mw > 0.0 && t_s >= options_.regulation_start_s &&
        t_s < options_.regulation_end_s) {
        // A 60 s taper at both ends, so switching the signal on or off is not itself a step.
        const double taper = std::min({1.0, (t_s - options_.regulation_start_s) / kTaperS,
                                       (options_.regulation_end_s - t_s) / kTaperS});
        double r = 0.0;
        for (std::size_t k = 0; k < period_s_.size(); ++k)
            r += amplitude_mw_[k] *
                 std::sin(2.0 * std::numbers::pi * t_s / period_s_[k] + phase_[k]);
        p += taper * r;
    }
    return p;
}

double ReferenceSignal::regulation_max_ramp_mw_per_s() const {
    double r = 0.0;
    for (std::size_t k = 0; k < period_s_.size(); ++k)
        r += amplitude_mw_[k] * 2.0 * std::numbers::pi / period_s_[k];
    return r;
}

}  // namespace packetgrid::sim
