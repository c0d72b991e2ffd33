// SPDX-License-Identifier: MIT
#pragma once

namespace packetgrid::core {

/// Speeds are multiples of real time (1 = real time) in (0, kMaxSpeed]: the one rule of
/// every command's --speed, the server's clock and the pacer's. Unpaced runs are asked for by
/// leaving the speed out, never by 0.
inline constexpr double kMaxSpeed = 1e4;
inline bool is_valid_speed(double speed) {
    return speed > 0.0 && speed <= kMaxSpeed;
}

}  // namespace packetgrid::core
