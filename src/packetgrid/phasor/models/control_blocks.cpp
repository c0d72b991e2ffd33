// SPDX-License-Identifier: MIT
#include "packetgrid/phasor/models/control_blocks.hpp"

#include <fmt/format.h>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::phasor::detail {

QuadraticSaturation fit_saturation(
    double e1, double se1, double e2, double se2, const std::string& who) {
    QuadraticSaturation s;
    if (!(e1 * se1 > 0.0) || !(e2 * se2 > 0.0)) return s;  // a zero point: no saturation
    const double a = std::sqrt(se1 * e1 / (se2 * e2));
    if (std::abs(a - 1.0) < 1e-12 || e1 == e2)
        throw core::ConfigError(
            fmt::format("{}: the saturation points ({}, {}) and ({}, {}) admit no quadratic fit",
                        who, e1, se1, e2, se2));
    s.a = e2 - (e1 - e2) / (a - 1.0);
    s.b = se2 * e2 * (a - 1.0) * (a - 1.0) / ((e1 - e2) * (e1 - e2));
    return s;
}

}  // namespace packetgrid::phasor::detail
