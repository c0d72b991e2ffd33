// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <cmath>
#include <complex>
#include <numbers>
#include <string_view>

#include "packetgrid/phasor/models/machine_frame.hpp"
#include "packetgrid/phasor/models/model_support.hpp"

namespace packetgrid::phasor {

/// Round-rotor machine (PSS/E's GENROU) with its quadratic saturation through S(1.0),
/// S(1.2); x''q = x''d. The equations and the initialization are ANDES's GENROU (after
/// OpenIPSL): psi''d = gd1 e'q + gd2 (x'd - xl) e''d, psi''q = gq1 e'd + (1 - gq1) e''q.
struct Genrou {
    static constexpr std::array<std::string_view, 1> kDyrNames{"GENROU"};
    static constexpr const char* kName = "GENROU";
    static constexpr std::array kStateNames{"delta", "omega", "e1q", "e1d", "e2d", "e2q"};
    static constexpr bool kHasFieldWinding = true;

    double td0p_s = 0, td0pp_s = 0, tq0p_s = 0, tq0pp_s = 0;
    double h_s = 0, d_pu = 0;
    double xd = 0, xq = 0, xdp = 0, xqp = 0, xdpp = 0, xl = 0;
    double s10 = 0, s12 = 0;

    // By compile(): ANDES's flux coefficients gd1, gq1, gd2, gq2, gqd, the saturation fit,
    // and the armature resistance (ZSORCE R) and base frequency of the generator and case.
    double gd1 = 0, gq1 = 0, gd2 = 0, gq2 = 0, gqd = 0;
    detail::QuadraticSaturation saturation;
    double ra = 0, omega_base = 0;

    template <class V>
    void visit(V& v) {
        v("T'do", td0p_s, {"s", "d-axis transient open-circuit time constant"},
          ParamRule::kPositive);
        v("T''do", td0pp_s, {"s", "d-axis subtransient open-circuit time constant"},
          ParamRule::kPositive);
        v("T'qo", tq0p_s, {"s", "q-axis transient open-circuit time constant"},
          ParamRule::kPositive);
        v("T''qo", tq0pp_s, {"s", "q-axis subtransient open-circuit time constant"},
          ParamRule::kPositive);
        v("H", h_s, {"s", "inertia constant"}, ParamRule::kPositive);
        v("D", d_pu, {"pu", "speed damping"}, ParamRule::kNonNegative);
        v("Xd", xd, {"pu", "d-axis synchronous reactance"}, ParamRule::kPositive);
        v("Xq", xq, {"pu", "q-axis synchronous reactance"}, ParamRule::kPositive);
        v("X'd", xdp, {"pu", "d-axis transient reactance"}, ParamRule::kPositive);
        v("X'q", xqp, {"pu", "q-axis transient reactance"}, ParamRule::kPositive);
        v("X''d", xdpp, {"pu", "subtransient reactance (X''q = X''d)"}, ParamRule::kPositive);
        v("Xl", xl, {"pu", "stator leakage reactance"}, ParamRule::kNonNegative);
        v("S(1.0)", s10, {"", "saturation at 1.0 pu flux"}, ParamRule::kNonNegative);
        v("S(1.2)", s12, {"", "saturation at 1.2 pu flux"}, ParamRule::kNonNegative);
    }
    const char* broken_rule(const DyrSite&) const {
        // The reactances' order that the coefficients (x'd - xl in denominators) need.
        if (!(xl < xdpp && xdpp < xdp && xdp <= xd && xdpp < xqp && xqp <= xq))
            return "the reactances violate Xl < X''d < X'd <= Xd and X''d < X'q <= Xq";
        if (s10 > 0.0 && s12 <= s10) return "S(1.2) must exceed S(1.0) when S(1.0) > 0";
        return nullptr;
    }

    void compile(const detail::PlantContext& at) {
        ra = at.generator.zsource_r_pu;
        omega_base = 2.0 * std::numbers::pi * at.frequency_hz;
        gd1 = (xdpp - xl) / (xdp - xl);
        gq1 = (xdpp - xl) / (xqp - xl);
        gd2 = (xdp - xdpp) / ((xdp - xl) * (xdp - xl));
        gq2 = (xqp - xdpp) / ((xqp - xl) * (xqp - xl));
        gqd = (xq - xl) / (xd - xl);
        // ANDES: S(1.2) = 0 is read as 1, so S(1.0) = 0 alone turns saturation off.
        saturation = detail::fit_saturation(1.0, s10, 1.2, s12 == 0.0 ? 1.0 : s12,
                                            std::string(kName) + " " + at.name);
    }
    std::array<double, 6> time_constants_s() const {
        return {1.0, 2.0 * h_s, td0p_s, tq0p_s, td0pp_s, tq0pp_s};
    }
    std::array<detail::WindupLimit, 0> windup_limits() const { return {}; }
    double inertia_2h_s() const { return 2.0 * h_s; }

    /// ANDES's GENROU initialization: the rotor angle from the subtransient flux with
    /// saturation, then the dq quantities and the four EMFs.
    detail::MachineSetpoint initialize(const detail::TerminalState& at,
                                       double* x,
                                       const detail::LimitCheck&) const {
        using detail::Complex;
        const Complex& v = at.v;
        const Complex& it = at.current;
        const Complex zs(ra, xdpp);
        const Complex psi20 = (it + v / zs) * zs;
        const double psi_abs = std::abs(psi20), psi_arg = std::arg(psi20);
        const double se0 = saturation(psi_abs);
        const double a = psi_abs * (1.0 + se0 * gqd);
        const double b = std::abs(it) * (xdpp - xq);
        const double gamma = psi_arg - std::arg(it);
        const double delta0 = std::atan(b * std::cos(gamma) / (b * std::sin(gamma) - a)) + psi_arg;
        const Complex tdq = std::polar(1.0, -delta0);
        const Complex psi20_dq = psi20 * tdq;
        const Complex it_dq = std::conj(it * tdq);
        const double psi2d0 = psi20_dq.real(), psi2q0 = -psi20_dq.imag();
        const double id0 = it_dq.imag(), iq0 = it_dq.real();
        const double vd0 = psi2q0 + xdpp * iq0 - ra * id0;
        const double vq0 = psi2d0 - xdpp * id0 - ra * iq0;
        const double tm0 = (vq0 + ra * iq0) * iq0 + (vd0 + ra * id0) * id0;
        const double vf0 = (se0 + 1.0) * psi2d0 + (xd - xdpp) * id0;
        x[0] = delta0;
        x[1] = 1.0;
        x[2] = id0 * (xdp - xd) - se0 * psi2d0 + vf0;
        x[3] = iq0 * (xq - xqp) - se0 * gqd * psi2q0;
        x[4] = id0 * (xl - xd) - se0 * psi2d0 + vf0;
        x[5] = -iq0 * (xl - xq) - se0 * gqd * psi2q0;
        return {vf0, vf0, tm0};
    }

    /// The stator and rotor equations, f[0 .. 6), the field winding's without its field
    /// voltage (f[2] = -XadIfd): add_field_voltage() adds it once the exciter's output, itself
    /// a function of XadIfd, is known.
    template <class S>
    detail::MachineTerms<S> equations(
        const S* x, const S& vr, const S& vi, const S& tm, S* f) const {
        using std::sqrt;
        detail::MachineTerms<S> m;
        detail::to_rotor_frame(x[0], vr, vi, m);
        const S psi2d = gd1 * x[2] + gd2 * (xdp - xl) * x[4];
        const S psi2q = gq1 * x[3] + (1.0 - gq1) * x[5];
        detail::stator(psi2d, psi2q, ra, xdpp, m);
        detail::swing(x[1], tm, m.te, h_s, d_pu, omega_base, vr, f);
        const S se = saturation(S(sqrt(psi2d * psi2d + psi2q * psi2q)));
        m.xadifd = x[2] + (xd - xdp) * (gd1 * m.id - gd2 * x[4] + gd2 * x[2]) + se * psi2d;
        const S xaqi1q =
            x[3] + (xq - xqp) * (gq2 * x[3] - gq2 * x[5] - gq1 * m.iq) + se * psi2q * gqd;
        f[2] = -m.xadifd;
        f[3] = -xaqi1q;
        f[4] = -x[4] + x[2] - (xdp - xl) * m.id;
        f[5] = -x[5] + x[3] + (xqp - xl) * m.iq;
        return m;
    }
    template <class S>
    void add_field_voltage(const S& vf, S* f) const {
        f[2] += vf;
    }
};

}  // namespace packetgrid::phasor
