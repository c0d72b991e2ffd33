// SPDX-License-Identifier: MIT
#include "packetgrid/sim/pacer.hpp"

#include <fmt/format.h>

#include <thread>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/percentile.hpp"

namespace packetgrid::sim {

Pacer::Pacer(double speed, double frame_s) : speed_(speed), frame_s_(frame_s) {
    if (!core::is_valid_speed(speed))
        throw core::ConfigError(
            fmt::format("speed {} violates 0 < speed <= {}", speed, core::kMaxSpeed));
}

void Pacer::before_frame(double t_s) {
    const auto now = std::chrono::steady_clock::now();
    if (!started_) {
        t0_ = now;
        started_ = true;
    }
    const auto due = t0_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                               std::chrono::duration<double>(t_s / speed_));
    if (now < due) std::this_thread::sleep_until(due);
    const double late_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - due).count();
    lateness_ms_.push_back(late_ms);
    if (late_ms > 1e3 * frame_s_ / speed_) ++overruns_;
}

nlohmann::ordered_json Pacer::summary() const {
    return {{"speed", speed_},
            {"frame_ms", 1e3 * frame_s_},
            {"frames", lateness_ms_.size()},
            {"overruns", overruns_},
            {"lateness_p50_ms", core::percentile(lateness_ms_, 0.5)},
            {"lateness_p99_ms", core::percentile(lateness_ms_, 0.99)},
            {"lateness_max_ms", core::percentile(lateness_ms_, 1.0)}};
}

}  // namespace packetgrid::sim
