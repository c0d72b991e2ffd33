// SPDX-License-Identifier: MIT
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>

namespace packetgrid::core {

/// Simulated time as an integer count of microseconds since the start of a run.
///
/// Every rate in packetgrid (grid step, device step, AGC and MPC periods) is an integer
/// multiple of the base step, so batch and real-time runs visit exactly the same instants;
/// a floating-point clock would drift apart from them after a few hundred thousand steps.
struct SimTime {
    std::int64_t us = 0;

    static constexpr SimTime from_us(std::int64_t v) { return SimTime{v}; }
    /// Rounds to the nearest microsecond; callers check representability with
    /// `is_whole_us` when a value must be exact (for example a step length).
    static SimTime from_seconds(double t_s) { return SimTime{std::llround(t_s * 1e6)}; }
    constexpr double seconds() const { return static_cast<double>(us) * 1e-6; }
    constexpr double hours() const { return static_cast<double>(us) / 3.6e9; }

    friend constexpr SimTime operator+(SimTime a, SimTime b) { return {a.us + b.us}; }
    friend constexpr SimTime operator-(SimTime a, SimTime b) { return {a.us - b.us}; }
    friend constexpr SimTime operator*(std::int64_t k, SimTime a) { return {k * a.us}; }
    friend constexpr auto operator<=>(SimTime a, SimTime b) = default;
};

/// True when `t_s` seconds is a whole, positive number of microseconds (to 1e-9 relative).
inline bool is_whole_us(double t_s) {
    if (!(t_s > 0.0) || t_s > 1e12) return false;
    const double us = t_s * 1e6;
    return std::abs(us - std::round(us)) <= 1e-9 * us;
}

/// The number of `step`s in `period` when `period` is a positive whole multiple of `step`,
/// else -1.
constexpr std::int64_t steps_per(SimTime period, SimTime step) {
    if (step.us <= 0 || period.us <= 0 || period.us % step.us != 0) return -1;
    return period.us / step.us;
}

}  // namespace packetgrid::core
