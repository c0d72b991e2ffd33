// SPDX-License-Identifier: MIT
#include "packetgrid/phasor/models/model_support.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::phasor {

const char* rule_text(ParamRule rule) {
    switch (rule) {
        case ParamRule::kPositive:
            return ">0";
        case ParamRule::kNonNegative:
            return ">=0";
        case ParamRule::kAny:
            break;
    }
    return "";
}

bool obeys(double v, ParamRule rule) {
    switch (rule) {
        case ParamRule::kPositive:
            return v > 0.0;
        case ParamRule::kNonNegative:
            return v >= 0.0;
        case ParamRule::kAny:
            break;
    }
    return true;
}

namespace detail {

void LimitCheck::operator()(const char* what, double v, double lo, double hi) const {
    const double slack = 1e-9 * std::max(1.0, std::abs(v));
    if (v < lo - slack || v > hi + slack)
        throw core::ConfigError(fmt::format(
            "machine {} (DYR line {}): its initial {} {} = {:.6g} lies outside [{:.6g}, {:.6g}]; "
            "the power flow asks more of it than its limits allow",
            plant_, line_, model_, what, v, lo, hi));
}

}  // namespace detail
}  // namespace packetgrid::phasor
