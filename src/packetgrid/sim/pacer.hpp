// SPDX-License-Identifier: MIT
#pragma once

#include <chrono>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

namespace packetgrid::sim {

/// Speeds are multiples of real time (1 = real time) in (0, kMaxSpeed]: the one rule of
/// every command's --speed. Unpaced runs are asked for by leaving the speed out, never by 0.
inline constexpr double kMaxSpeed = 1e4;
inline bool is_valid_speed(double speed) {
    return speed > 0.0 && speed <= kMaxSpeed;
}

/// Real-time pacing of a loop of frames: each frame starts at its wall-clock time (at the
/// speed factor). Lateness is how late a frame starts; an overrun is a frame that starts more
/// than one frame late, a missed deadline of the frame before it.
class Pacer {
  public:
    /// `frame_s`: simulated seconds per frame. Throws core::ConfigError for a bad speed.
    Pacer(double speed, double frame_s);
    /// Waits until simulated time t_s is due (the first call starts the clock).
    void before_frame(double t_s);
    /// speed, frame_ms, frames, overruns, lateness p50/p99/max in ms.
    nlohmann::ordered_json summary() const;

  private:
    double speed_, frame_s_;
    std::chrono::steady_clock::time_point t0_;
    bool started_ = false;
    std::vector<double> lateness_ms_;
    std::int64_t overruns_ = 0;
};

}  // namespace packetgrid::sim
