// SPDX-License-Identifier: MIT
#pragma once

// The blocks the dynamic models are built of, written once on the scalar S: double in every
// Newton iteration, Eigen's forward-mode dual number (AutoDiffScalar) when the Jacobian is
// refreshed, so the Jacobian is the equations' exact derivative. A block that switches (a
// limit, a saturation threshold) switches on the value and carries the derivative of the
// branch it takes.

#include <cmath>
#include <string>

namespace packetgrid::phasor::detail {

inline double value_of(double x) {
    return x;
}
template <class S>
double value_of(const S& x) {
    return x.value();
}

/// A constant as a scalar of `ref`'s kind: a dual number gets a zero derivative of `ref`'s
/// size, since Eigen's dual numbers do not combine an empty derivative with a sized one.
inline double constant_like(double, double v) {
    return v;
}
template <class S>
S constant_like(const S& ref, double v) {
    return S(v, S::DerType::Zero(ref.derivatives().size()));
}

/// PSS/E's quadratic saturation S(x) = B (x - A)^2 / x above A, from two points (E1, S(E1)),
/// (E2, S(E2)) as ANDES fits them; a zero point turns it off.
struct QuadraticSaturation {
    double a = 0.0, b = 0.0;
    template <class S>
    S operator()(const S& x) const {
        if (b == 0.0 || !(value_of(x) > a)) return constant_like(x, 0.0);
        return b * (x - a) * (x - a) / x;
    }
};

/// The fit through (e1, se1), (e2, se2); none (S = 0) when a point is zero. Throws
/// core::ConfigError naming `who` ("EXDC2 <plant>") for two points no quadratic passes
/// through.
QuadraticSaturation fit_saturation(
    double e1, double se1, double e2, double se2, const std::string& who);

/// Lead-lag (1 + s t_lead) / (1 + s t_lag) whose lag state is `x`; with t_lag = 0 the block
/// passes its input (its state is then algebraic).
template <class S>
S lead_lag(const S& u, const S& x, double t_lead, double t_lag) {
    if (t_lag > 0.0) return x + (t_lead / t_lag) * (u - x);
    return u;
}

/// A non-windup limit: the signal held inside [lo, hi].
template <class S>
S clamped(const S& v, double lo, double hi) {
    if (value_of(v) < lo) return constant_like(v, lo);
    if (value_of(v) > hi) return constant_like(v, hi);
    return v;
}

/// IEEE 421.5's rectifier regulation FEX(IN).
template <class S>
S rectifier_fex(const S& in) {
    using std::sqrt;
    const double v = value_of(in);
    if (v <= 0.0) return constant_like(in, 1.0);
    if (v <= 0.433) return 1.0 - 0.577 * in;
    if (v <= 0.75) return sqrt(0.75 - in * in);
    if (v <= 1.0) return 1.732 * (1.0 - in);
    return constant_like(in, 0.0);
}

}  // namespace packetgrid::phasor::detail
