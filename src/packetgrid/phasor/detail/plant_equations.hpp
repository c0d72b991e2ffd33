// SPDX-License-Identifier: MIT
#pragma once

// The equations of one plant (machine, exciter, governor) as T x' = f(x, V), written once as
// a template on the scalar: evaluated on doubles in every Newton iteration and on Eigen's
// forward-mode dual numbers (AutoDiffScalar) when the Jacobian is refreshed, so the Jacobian
// is the equations' exact derivative. docs/dynamics.md has the equations and their sources
// (ANDES's GENROU, EXDC2 and TGOV1; IEEE 421.5 for the exciters; PSS/E for IEEEG1).
//
// Frames and units: the network's voltages Vr + jVi are system per unit; the machine's
// quantities are on its own base mBase; vd = V sin(delta - theta), vq = V cos(delta - theta),
// so Ir + jIi = (Id + jIq) e^{j(delta - pi/2)}; the injected current is scaled by
// mBase / SBASE.

#include <algorithm>
#include <array>
#include <cmath>
#include <type_traits>
#include <variant>

#include "packetgrid/phasor/dynamic_models.hpp"

namespace packetgrid::phasor::detail {

constexpr int kMaxPlantStates = 17;  // GENROU 6 + an exciter's 5 + IEEEG1's 6
constexpr int kMaxPlantLocals = kMaxPlantStates + 2;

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

/// A state held between limits with anti-windup (the state stops at the limit): its index in
/// the plant and the limits.
struct WindupLimit {
    int state = 0;
    double lo = 0.0, hi = 0.0;
};

/// A plant compiled for the solver: the models' parameters with their derived constants,
/// the set-points found by initialization, and the layout of its states.
struct CompiledPlant {
    PlantModel model;
    int bus = 0;              ///< bus row
    double scale = 1.0;       ///< mBase / SBASE
    double omega_base = 0.0;  ///< 2 pi f, rad/s
    double two_h_s = 0.0;     ///< M = 2H on mBase, s (0: an infinite bus)
    double ra = 0.0;          ///< armature resistance (ZSORCE R)
    double xs = 0.0;          ///< x''d (GENROU) or x'd (GENCLS, ZSORCE X)
    // GENROU's flux coefficients (ANDES's gd1, gq1, gd2, gq2, gqd).
    double gd1 = 0, gq1 = 0, gd2 = 0, gq2 = 0, gqd = 0;
    QuadraticSaturation machine_sat, exciter_sat;
    double e1q_classical = 0.0;  ///< GENCLS's constant internal voltage
    double p_static = 0.0;       ///< a StaticSource's active power, mBase pu
    double v_set = 1.0;          ///< and the voltage it holds, pu
    double vf_fixed = 0.0;       ///< field voltage when there is no exciter
    double tm_fixed = 0.0;       ///< mechanical torque when there is no governor
    double vref = 0.0;           ///< exciter voltage reference
    double pref = 0.0;           ///< governor load reference
    int n_states = 0;
    int exciter_first = 0, governor_first = 0;
    std::array<double, kMaxPlantStates> t_const{};  ///< T of T x' = f; 0 makes a state algebraic
    std::array<WindupLimit, 4> windup{};
    int n_windup = 0;
    bool in_service = true;
};

/// Quantities a plant reports at a solution (machine base except where named).
struct PlantMonitor {
    double pe = 0, qe = 0, tm = 0, vf = 0, xadifd = 0, te = 0;
};

template <class S>
S lead_lag(const S& u, const S& x, double t_lead, double t_lag) {
    if (t_lag > 0.0) return x + (t_lead / t_lag) * (u - x);
    return u;
}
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

template <class S>
struct MachineTerms {
    S id, iq, vd, vq, te, xadifd, pe, qe;
};

/// Stator algebra and rotor equations of the machine. Writes f[0 .. machine states), the
/// field winding's without its field voltage (f[2] = -XadIfd), which the caller adds once
/// the exciter's output, itself a function of XadIfd, is known.
template <class S>
MachineTerms<S> machine_equations(
    const CompiledPlant& p, const S* x, const S& vr, const S& vi, const S& tm, S* f) {
    using std::cos;
    using std::sin;
    using std::sqrt;
    const S& delta = x[0];
    const S& omega = x[1];
    const S sd = sin(delta), cd = cos(delta);
    MachineTerms<S> m;
    m.vd = vr * sd - vi * cd;
    m.vq = vr * cd + vi * sd;
    S psi2d, psi2q;
    const Genrou* g = std::get_if<Genrou>(&p.model.machine);
    if (g) {
        psi2d = p.gd1 * x[2] + p.gd2 * (g->xdp - g->xl) * x[4];
        psi2q = p.gq1 * x[3] + (1.0 - p.gq1) * x[5];
    } else {
        psi2d = constant_like(vr, p.e1q_classical);
        psi2q = constant_like(vr, 0.0);
    }
    // [xs ra; -ra xs] [Id; Iq] = [psi2d - vq; vd - psi2q]  (x''q = x''d = xs)
    const double det = p.xs * p.xs + p.ra * p.ra;
    const S rd = psi2d - m.vq, rq = m.vd - psi2q;
    m.id = (p.xs * rd - p.ra * rq) / det;
    m.iq = (p.ra * rd + p.xs * rq) / det;
    const S psid = p.ra * m.iq + m.vq;
    const S psiq = -(p.ra * m.id + m.vd);
    m.te = psid * m.iq - psiq * m.id;
    m.pe = m.vd * m.id + m.vq * m.iq;
    m.qe = m.vq * m.id - m.vd * m.iq;
    const double h = g ? g->h_s : std::get<Gencls>(p.model.machine).h_s;
    const double d = g ? g->d_pu : std::get<Gencls>(p.model.machine).d_pu;
    if (h == 0.0) {  // PSS/E's infinite bus: angle and speed fixed
        f[0] = constant_like(vr, 0.0);
        f[1] = constant_like(vr, 0.0);
    } else {
        f[0] = p.omega_base * (omega - 1.0);
        f[1] = tm - m.te - d * (omega - 1.0);
    }
    if (!g) {
        m.xadifd = constant_like(vr, p.e1q_classical);
        return m;
    }
    const S se = p.machine_sat(S(sqrt(psi2d * psi2d + psi2q * psi2q)));
    m.xadifd = x[2] + (g->xd - g->xdp) * (p.gd1 * m.id - p.gd2 * x[4] + p.gd2 * x[2]) + se * psi2d;
    const S xaqi1q =
        x[3] + (g->xq - g->xqp) * (p.gq2 * x[3] - p.gq2 * x[5] - p.gq1 * m.iq) + se * psi2q * p.gqd;
    f[2] = -m.xadifd;
    f[3] = -xaqi1q;
    f[4] = -x[4] + x[2] - (g->xdp - g->xl) * m.id;
    f[5] = -x[5] + x[3] + (g->xqp - g->xl) * m.iq;
    return m;
}

/// The exciter's field voltage from its states (output only; no derivatives).
template <class S>
S exciter_output(const CompiledPlant& p, const S* x, const S& omega, const S& vt, const S& xadifd) {
    const int e = p.exciter_first;
    if (const auto* ex = std::get_if<Exdc2>(&p.model.exciter)) {
        (void)ex;
        return omega * x[e + 3];  // ANDES: EXDC2's output multiplied by speed
    }
    if (const auto* ac = std::get_if<Esac1a>(&p.model.exciter)) {
        const S& ve = x[e + 3];
        if (ac->kc == 0.0) return ve;
        return ve * rectifier_fex(S(ac->kc * xadifd / ve));
    }
    if (std::holds_alternative<Sexs>(p.model.exciter)) return x[e + 1];
    if (const auto* st = std::get_if<Exst1>(&p.model.exciter))
        return clamped(x[e + 2], value_of(vt) * st->vrmin,
                       value_of(vt) * st->vrmax - st->kc * value_of(xadifd));
    return constant_like(vt, p.vf_fixed);
}

/// The exciter's derivatives, f[exciter_first ..].
template <class S>
void exciter_equations(
    const CompiledPlant& p, const S* x, const S& vt, const S& xadifd, const S& efd, S* f) {
    const int e = p.exciter_first;
    if (const auto* ex = std::get_if<Exdc2>(&p.model.exciter)) {
        // states: sensed voltage, lead-lag, regulator (windup), exciter vp, rate feedback
        const S wy = (ex->kf / ex->tf1_s) * (x[e + 3] - x[e + 4]);
        const S vi = p.vref - x[e] - wy;
        f[e] = vt - x[e];
        f[e + 1] = vi - x[e + 1];
        f[e + 2] = ex->ka * lead_lag(vi, x[e + 1], ex->tc_s, ex->tb_s) - x[e + 2];
        f[e + 3] = x[e + 2] - (ex->ke + p.exciter_sat(x[e + 3])) * x[e + 3];
        f[e + 4] = x[e + 3] - x[e + 4];
    } else if (const auto* ac = std::get_if<Esac1a>(&p.model.exciter)) {
        // states: sensed voltage, lead-lag, amplifier VA (windup), exciter VE, rate feedback
        const S& ve = x[e + 3];
        const S vfe = ac->kd * xadifd + (ac->ke + p.exciter_sat(ve)) * ve;
        const S vf = (ac->kf / ac->tf_s) * (vfe - x[e + 4]);
        const S verr = p.vref - x[e] - vf;
        f[e] = vt - x[e];
        f[e + 1] = verr - x[e + 1];
        f[e + 2] = ac->ka * lead_lag(verr, x[e + 1], ac->tc_s, ac->tb_s) - x[e + 2];
        f[e + 3] = clamped(x[e + 2], ac->vrmin, ac->vrmax) - vfe;
        f[e + 4] = vfe - x[e + 4];
    } else if (const auto* sx = std::get_if<Sexs>(&p.model.exciter)) {
        // states: lead-lag, field voltage (windup)
        const S verr = p.vref - vt;
        f[e] = verr - x[e];
        f[e + 1] = sx->k * lead_lag(verr, x[e], sx->ta_tb * sx->tb_s, sx->tb_s) - x[e + 1];
    } else if (const auto* st = std::get_if<Exst1>(&p.model.exciter)) {
        // states: sensed voltage, lead-lag, regulator VR (windup), rate feedback
        const S vfb = (st->kf / st->tf_s) * (efd - x[e + 3]);
        const S vi = clamped(S(p.vref - x[e] - vfb), st->vimin, st->vimax);
        f[e] = vt - x[e];
        f[e + 1] = vi - x[e + 1];
        f[e + 2] = st->ka * lead_lag(vi, x[e + 1], st->tc_s, st->tb_s) - x[e + 2];
        f[e + 3] = efd - x[e + 3];
    }
}

/// The governor's mechanical torque from its states.
template <class S>
S governor_output(const CompiledPlant& p, const S* x) {
    const int k = p.governor_first;
    const S& omega = x[1];
    if (const auto* tg = std::get_if<Tgov1>(&p.model.governor))
        return lead_lag(x[k], x[k + 1], tg->t2_s, tg->t3_s) - tg->dt * (omega - 1.0);
    if (const auto* ie = std::get_if<Ieeeg1>(&p.model.governor))
        return ie->k1 * x[k + 2] + ie->k3 * x[k + 3] + ie->k5 * x[k + 4] + ie->k7 * x[k + 5];
    return constant_like(x[0], p.tm_fixed);
}

template <class S>
void governor_equations(const CompiledPlant& p, const S* x, S* f) {
    const int k = p.governor_first;
    const S dw = x[1] - 1.0;
    if (const auto* tg = std::get_if<Tgov1>(&p.model.governor)) {
        // states: valve (windup), turbine lead-lag
        f[k] = (p.pref - dw) / tg->r_pu - x[k];
        f[k + 1] = x[k] - x[k + 1];
    } else if (const auto* ie = std::get_if<Ieeeg1>(&p.model.governor)) {
        // states: speed lead-lag, gate (windup, rate-limited), four turbine sections
        const S speed_term = ie->k * lead_lag(dw, x[k], ie->t2_s, ie->t1_s);
        f[k] = dw - x[k];
        f[k + 1] = clamped(S((p.pref - speed_term - x[k + 1]) / ie->t3_s), ie->uc, ie->uo);
        f[k + 2] = x[k + 1] - x[k + 2];
        f[k + 3] = x[k + 2] - x[k + 3];
        f[k + 4] = x[k + 3] - x[k + 4];
        f[k + 5] = x[k + 4] - x[k + 5];
    }
}

/// The whole plant: f (n_states) and the current it injects into its bus (system base).
template <class S>
void plant_equations(const CompiledPlant& p,
                     const S* x,
                     const S& vr,
                     const S& vi,
                     S* f,
                     S& ir,
                     S& ii,
                     PlantMonitor* monitor = nullptr) {
    using std::sqrt;
    const S vt = sqrt(vr * vr + vi * vi);
    if (std::holds_alternative<StaticSource>(p.model.machine)) {
        // One algebraic state, its reactive power q: V = v_set while q is inside its limits.
        // I = conj(S / V) = (P - jq)(vr + jvi) / |V|^2.
        const S v2 = vr * vr + vi * vi;
        f[0] = p.v_set - vt;
        ir = p.scale * (p.p_static * vr + x[0] * vi) / v2;
        ii = p.scale * (p.p_static * vi - x[0] * vr) / v2;
        if (monitor) *monitor = {p.p_static, value_of(x[0]), 0.0, 0.0, 0.0, 0.0};
        return;
    }
    // XadIfd is an explicit function of the states and the voltage (the field voltage acts
    // only through e'q's derivative), so the exciter's output, which EXST1's and ESAC1A's
    // rectifier terms make depend on IFD, follows it in one pass.
    const S tm = governor_output(p, x);
    MachineTerms<S> m = machine_equations(p, x, vr, vi, tm, f);
    const S vf = exciter_output(p, x, x[1], vt, m.xadifd);
    if (std::holds_alternative<Genrou>(p.model.machine)) f[2] += vf;
    exciter_equations(p, x, vt, m.xadifd, vf, f);
    governor_equations(p, x, f);
    using std::cos;
    using std::sin;
    const S sd = sin(x[0]), cd = cos(x[0]);
    ir = p.scale * (m.id * sd + m.iq * cd);
    ii = p.scale * (m.iq * sd - m.id * cd);
    if (monitor) {
        monitor->pe = value_of(m.pe);
        monitor->qe = value_of(m.qe);
        monitor->tm = value_of(tm);
        monitor->vf = value_of(vf);
        monitor->xadifd = value_of(m.xadifd);
        monitor->te = value_of(m.te);
    }
}

}  // namespace packetgrid::phasor::detail
