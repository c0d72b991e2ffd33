// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <string_view>

#include "packetgrid/phasor/models/control_blocks.hpp"
#include "packetgrid/phasor/models/model_support.hpp"

namespace packetgrid::phasor {

/// IEEE type DC2A (PSS/E's EXDC2; IEEEX1 has the same structure and is read into it, as
/// ANDES does), as ANDES has it: TE vp' = VR - (KE + SE(vp)) vp, output EFD = omega vp.
struct Exdc2 {
    static constexpr std::array<std::string_view, 2> kDyrNames{"EXDC2", "IEEEX1"};
    static constexpr const char* kName = "EXDC2";
    static constexpr std::array kStateNames{"vm_sensed", "lead_lag", "vr", "vp", "rate_feedback"};

    double tr_s = 0, ka = 0, ta_s = 0, tb_s = 0, tc_s = 0, vrmax = 0, vrmin = 0, ke = 0, te_s = 0,
           kf = 0, tf1_s = 0, sw = 0, e1 = 0, se1 = 0, e2 = 0, se2 = 0;

    // By compile(): the saturation fit. By initialize(): the voltage reference.
    detail::QuadraticSaturation saturation;
    double vref = 0.0;

    template <class V>
    void visit(V& v) {
        v("TR", tr_s, {"s", "voltage transducer time constant"}, ParamRule::kNonNegative);
        v("KA", ka, {"pu", "regulator gain"}, ParamRule::kPositive);
        v("TA", ta_s, {"s", "regulator time constant"}, ParamRule::kNonNegative);
        v("TB", tb_s, {"s", "lead-lag's lag time constant"}, ParamRule::kNonNegative);
        v("TC", tc_s, {"s", "lead-lag's lead time constant"}, ParamRule::kNonNegative);
        v("VRMAX", vrmax, {"pu", "regulator output maximum"});
        v("VRMIN", vrmin, {"pu", "regulator output minimum"});
        v("KE", ke, {"pu", "exciter field constant"});
        v("TE", te_s, {"s", "exciter time constant"}, ParamRule::kPositive);
        v("KF", kf, {"pu", "rate feedback gain"}, ParamRule::kNonNegative);
        v("TF1", tf1_s, {"s", "rate feedback time constant"}, ParamRule::kPositive);
        v("SWITCH", sw, {"", "PSS/E's switch (not used)"});
        v("E1", e1, {"pu", "field voltage of the first saturation point"}, ParamRule::kNonNegative);
        v("SE(E1)", se1, {"", "saturation at E1"}, ParamRule::kNonNegative);
        v("E2", e2, {"pu", "field voltage of the second saturation point"},
          ParamRule::kNonNegative);
        v("SE(E2)", se2, {"", "saturation at E2"}, ParamRule::kNonNegative);
    }
    const char* broken_rule(const DyrSite&) const {
        if (vrmax < vrmin) return "VRMAX < VRMIN";
        return nullptr;
    }

    void compile(const detail::PlantContext& at) {
        saturation = detail::fit_saturation(e1, se1, e2, se2, std::string(kName) + " " + at.name);
    }
    std::array<double, 5> time_constants_s() const { return {tr_s, tb_s, ta_s, te_s, tf1_s}; }
    std::array<detail::WindupLimit, 1> windup_limits() const { return {{{2, vrmin, vrmax}}}; }

    void initialize(double vf0, double, double vt0, double* x, const detail::LimitCheck& check) {
        const double vp = vf0;  // the output is omega * vp and omega = 1
        const double vr = (ke + saturation(vp)) * vp;
        check("regulator output VR", vr, vrmin, vrmax);
        const double vi = vr / ka;
        x[0] = vt0;
        x[1] = vi;
        x[2] = vr;
        x[3] = vp;
        x[4] = vp;
        vref = vi + vt0;
    }
    /// Writes f[0 .. 5) and returns the field voltage.
    template <class S>
    S equations(const S* x, const S& omega, const S& vt, const S&, S* f) const {
        const S efd = omega * x[3];  // ANDES: EXDC2's output multiplied by speed
        const S wy = (kf / tf1_s) * (x[3] - x[4]);
        const S vi = vref - x[0] - wy;
        f[0] = vt - x[0];
        f[1] = vi - x[1];
        f[2] = ka * detail::lead_lag(vi, x[1], tc_s, tb_s) - x[2];
        f[3] = x[2] - (ke + saturation(x[3])) * x[3];
        f[4] = x[3] - x[4];
        return efd;
    }
};

}  // namespace packetgrid::phasor
