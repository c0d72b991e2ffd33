// SPDX-License-Identifier: MIT
#pragma once

// The frame the synchronous machines share (ANDES's conventions, docs/dynamics.md,
// "Models"): the network voltage in the rotor's dq frame, vd = V sin(delta - theta),
// vq = V cos(delta - theta); the stator algebra behind x''q = x''d with no speed term; the
// swing equation delta' = 2 pi f (omega - 1), M omega' = tm - te - D (omega - 1), M = 2H.
// Per unit on the machine base.

#include <cmath>

#include "packetgrid/phasor/models/control_blocks.hpp"

namespace packetgrid::phasor::detail {

template <class S>
struct MachineTerms {
    S id, iq, vd, vq, te, xadifd, pe, qe;
};

/// The terminal voltage vr + j vi in the frame of the rotor at `delta`.
template <class S>
void to_rotor_frame(const S& delta, const S& vr, const S& vi, MachineTerms<S>& m) {
    using std::cos;
    using std::sin;
    const S sd = sin(delta), cd = cos(delta);
    m.vd = vr * sd - vi * cd;
    m.vq = vr * cd + vi * sd;
}

/// The stator currents behind the subtransient fluxes psi''d, psi''q and the reactance xs
/// (x''q = x''d = xs), then the air-gap torque and the terminal powers.
template <class S>
void stator(const S& psi2d, const S& psi2q, double ra, double xs, MachineTerms<S>& m) {
    // [xs ra; -ra xs] [Id; Iq] = [psi2d - vq; vd - psi2q]
    const double det = xs * xs + ra * ra;
    const S rd = psi2d - m.vq, rq = m.vd - psi2q;
    m.id = (xs * rd - ra * rq) / det;
    m.iq = (ra * rd + xs * rq) / det;
    const S psid = ra * m.iq + m.vq;
    const S psiq = -(ra * m.id + m.vd);
    m.te = psid * m.iq - psiq * m.id;
    m.pe = m.vd * m.id + m.vq * m.iq;
    m.qe = m.vq * m.id - m.vd * m.iq;
}

/// f[0], f[1] of the rotor: H = 0 is PSS/E's infinite bus (angle and speed fixed).
template <class S>
void swing(const S& omega,
           const S& tm,
           const S& te,
           double h_s,
           double d_pu,
           double omega_base,
           const S& ref,
           S* f) {
    if (h_s == 0.0) {
        f[0] = constant_like(ref, 0.0);
        f[1] = constant_like(ref, 0.0);
    } else {
        f[0] = omega_base * (omega - 1.0);
        f[1] = tm - te - d_pu * (omega - 1.0);
    }
}

/// The current a machine injects, Ir + jIi = (Id + jIq) e^{j(delta - pi/2)}, scaled to the
/// system base by `scale` = mBase / SBASE.
template <class S>
void injected_current(const S& delta, const MachineTerms<S>& m, double scale, S& ir, S& ii) {
    using std::cos;
    using std::sin;
    const S sd = sin(delta), cd = cos(delta);
    ir = scale * (m.id * sd + m.iq * cd);
    ii = scale * (m.iq * sd - m.id * cd);
}

}  // namespace packetgrid::phasor::detail
