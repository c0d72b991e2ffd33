// SPDX-License-Identifier: MIT
#include "packetgrid/control/agc.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"

namespace packetgrid::control {

bool AreaAgcOptions::is_valid(core::Refusal* why) const {
    if (!core::check_rules(*this, why)) return false;
    const std::size_t participant_count = participants.size();
    PG_CHECK_OPTION(why, participant_count, participant_count > 0);
    for (const auto& p : participants)
        if (!p.is_valid(why)) return false;
    return true;
}

std::vector<double> water_fill(double demand,
                               const std::vector<double>& alpha,
                               const std::vector<double>& lo,
                               const std::vector<double>& hi) {
    // share_j(lambda) = clamp(alpha_j lambda, lo_j, hi_j): proportional to alpha among the
    // units not at a bound. The total is piecewise linear and non-decreasing in lambda with
    // breakpoints at lo_j / alpha_j and hi_j / alpha_j; find the piece that meets the demand.
    const std::size_t n = alpha.size();
    auto shares_at = [&](double lambda) {
        std::vector<double> s(n);
        for (std::size_t j = 0; j < n; ++j) s[j] = std::clamp(alpha[j] * lambda, lo[j], hi[j]);
        return s;
    };
    auto total_at = [&](double lambda) {
        double t = 0.0;
        for (std::size_t j = 0; j < n; ++j) t += std::clamp(alpha[j] * lambda, lo[j], hi[j]);
        return t;
    };
    std::vector<double> breaks;
    for (std::size_t j = 0; j < n; ++j) {
        breaks.push_back(lo[j] / alpha[j]);
        breaks.push_back(hi[j] / alpha[j]);
    }
    if (breaks.empty()) return {};
    std::sort(breaks.begin(), breaks.end());
    if (demand <= total_at(breaks.front())) return shares_at(breaks.front());
    if (demand >= total_at(breaks.back())) return shares_at(breaks.back());
    for (std::size_t k = 1; k < breaks.size(); ++k) {
        const double t0 = total_at(breaks[k - 1]), t1 = total_at(breaks[k]);
        if (demand <= t1 && t1 > t0) {
            const double lambda =
                breaks[k - 1] + (breaks[k] - breaks[k - 1]) * (demand - t0) / (t1 - t0);
            return shares_at(lambda);
        }
    }
    return shares_at(breaks.back());
}

AreaAgc::AreaAgc(AreaAgcOptions options, double period_s)
    : options_(std::move(options)), period_s_(period_s) {
    core::require_valid(options_, "agc");
    limited_.assign(options_.participants.size(), false);
}

void AreaAgc::update(double ace_mw,
                     const std::vector<ParticipantState>& states,
                     std::vector<double>& share_mw,
                     std::vector<AgcLimitEvent>* events) {
    const auto& parts = options_.participants;
    const std::size_t n = parts.size();
    // This cycle's reachable range of each unit: its power/SoC range narrowed by its ramp
    // limit around what it delivers now.
    std::vector<double> lo(n), hi(n);
    double reach_lo = 0.0, reach_hi = 0.0;
    for (std::size_t j = 0; j < n; ++j) {
        const auto& s = states[j];
        const double step = s.ramp_mw_per_s * period_s_;
        double l = std::max(s.lower_mw, s.previous_mw - step);
        double h = std::min(s.upper_mw, s.previous_mw + step);
        // Ramp window and range apart: go as far towards the range as the ramp allows.
        if (l > h)
            l = h = s.lower_mw > s.previous_mw + step ? s.previous_mw + step : s.previous_mw - step;
        lo[j] = l, hi[j] = h;
        reach_lo += l, reach_hi += h;
    }
    // Anti-windup (conditional integration): the integrator never asks for more than the
    // participants can reach this cycle, so a saturated or ramp-limited unit does not wind
    // it up and cause an overshoot when the others catch up.
    z_mw_ = std::clamp(z_mw_ - options_.ki_per_s * period_s_ * ace_mw, reach_lo, reach_hi);
    command_mw_ = z_mw_ - options_.kp * ace_mw;

    std::map<int, std::vector<std::size_t>> tiers;
    for (std::size_t j = 0; j < n; ++j) tiers[parts[j].tier].push_back(j);
    share_mw.assign(n, 0.0);
    double remaining = command_mw_;
    for (const auto& [tier, members] : tiers) {
        std::vector<double> alpha, tier_lo, tier_hi;
        for (std::size_t j : members) {
            alpha.push_back(parts[j].factor);
            tier_lo.push_back(lo[j]);
            tier_hi.push_back(hi[j]);
        }
        const auto shares = water_fill(remaining, alpha, tier_lo, tier_hi);
        for (std::size_t k = 0; k < members.size(); ++k) {
            share_mw[members[k]] = shares[k];
            remaining -= shares[k];
        }
    }
    // Log units reaching or leaving a power/SoC limit in the direction of the command.
    for (std::size_t j = 0; j < n; ++j) {
        const auto& s = states[j];
        // Hysteresis of 0.1 MW so that a limit that wobbles (a fleet at its offer) is
        // logged once, not every cycle.
        const double band = limited_[j] ? 0.1 : 1e-9;
        const bool at_limit = (command_mw_ < 0.0 && share_mw[j] <= s.lower_mw + band) ||
                              (command_mw_ > 0.0 && share_mw[j] >= s.upper_mw - band);
        if (at_limit != limited_[j] && events)
            events->push_back({static_cast<int>(j), at_limit, share_mw[j]});
        limited_[j] = at_limit;
    }
}

}  // namespace packetgrid::control
