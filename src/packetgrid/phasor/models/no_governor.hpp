// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <string_view>

#include "packetgrid/phasor/models/control_blocks.hpp"
#include "packetgrid/phasor/models/model_support.hpp"

namespace packetgrid::phasor {

/// A machine without a governor: its mechanical torque stays where it is set (initially the
/// steady state's; set_power_reference moves it).
struct NoGovernor {
    static constexpr std::array<std::string_view, 0> kDyrNames{};
    static constexpr const char* kName = "no governor";
    static constexpr std::array<const char*, 0> kStateNames{};

    // By initialize() and set_power_reference(): the torque held, machine base.
    double tm = 0.0;

    void compile(const detail::PlantContext&) {}
    std::array<double, 0> time_constants_s() const { return {}; }
    std::array<detail::WindupLimit, 0> windup_limits() const { return {}; }
    void initialize(double tm0, double*, const detail::LimitCheck&) { tm = tm0; }
    void set_power_reference(double p_pu) { tm = p_pu; }
    template <class S>
    S equations(const S*, const S& omega, S*) const {
        return detail::constant_like(omega, tm);
    }
};

}  // namespace packetgrid::phasor
