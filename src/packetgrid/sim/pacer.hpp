// SPDX-License-Identifier: MIT
#pragma once

#include <chrono>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

#include "packetgrid/core/speed.hpp"

namespace packetgrid::sim {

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
