// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <string_view>

#include "packetgrid/phasor/models/control_blocks.hpp"
#include "packetgrid/phasor/models/model_support.hpp"

namespace packetgrid::phasor {

/// A machine without an exciter: its field voltage stays at its initial value.
struct NoExciter {
    static constexpr std::array<std::string_view, 0> kDyrNames{};
    static constexpr const char* kName = "no exciter";
    static constexpr std::array<const char*, 0> kStateNames{};

    // By initialize(): the field voltage held, machine base.
    double vf = 0.0;

    void compile(const detail::PlantContext&) {}
    std::array<double, 0> time_constants_s() const { return {}; }
    std::array<detail::WindupLimit, 0> windup_limits() const { return {}; }
    void initialize(double vf0, double, double, double*, const detail::LimitCheck&) { vf = vf0; }
    template <class S>
    S equations(const S*, const S&, const S& vt, const S&, S*) const {
        return detail::constant_like(vt, vf);
    }
};

}  // namespace packetgrid::phasor
