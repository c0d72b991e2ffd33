// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the VPP server's clock. Server time runs from 0 when the
// server starts listening, at its speed (2: twice real time); the decision periods of an
// online VPP and every deadline are on it.

#include <algorithm>
#include <chrono>
#include <cstddef>

namespace packetgrid::net::detail {

class ServerClock {
  public:
    explicit ServerClock(double speed) : speed_(speed) {}
    /// Server time 0 is now.
    void start() { t0_ = std::chrono::steady_clock::now(); }
    double now_s() const {
        return speed_ *
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    }
    /// When server time `t_s` is due, on the steady clock.
    std::chrono::steady_clock::time_point at(double t_s) const {
        return t0_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                         std::chrono::duration<double>(t_s / speed_));
    }
    double speed() const { return speed_; }

  private:
    double speed_;
    std::chrono::steady_clock::time_point t0_ = std::chrono::steady_clock::now();
};

/// A connection's token bucket: `rate` messages per second with a burst of one second's
/// worth, full at the start.
class RateLimiter {
  public:
    explicit RateLimiter(double rate)
        : rate_(rate), tokens_(rate), last_refill_(std::chrono::steady_clock::now()) {}
    /// Whether `items` more messages are within the rate (they are then counted).
    bool admit(std::size_t items) {
        const auto now = std::chrono::steady_clock::now();
        tokens_ = std::min(
            rate_, tokens_ + rate_ * std::chrono::duration<double>(now - last_refill_).count());
        last_refill_ = now;
        if (tokens_ < static_cast<double>(items)) return false;
        tokens_ -= static_cast<double>(items);
        return true;
    }

  private:
    double rate_, tokens_;
    std::chrono::steady_clock::time_point last_refill_;
};

}  // namespace packetgrid::net::detail
