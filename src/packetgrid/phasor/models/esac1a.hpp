// SPDX-License-Identifier: MIT
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string_view>

#include "packetgrid/phasor/models/control_blocks.hpp"
#include "packetgrid/phasor/models/model_support.hpp"

namespace packetgrid::phasor {

/// IEEE type AC1A (PSS/E's ESAC1A) with its rectifier regulation: VR = VA clamped to
/// VRMIN-VRMAX, TE VE' = VR - VFE, VFE = KD IFD + (KE + SE(VE)) VE, EFD = VE FEX(KC IFD / VE).
struct Esac1a {
    static constexpr std::array<std::string_view, 1> kDyrNames{"ESAC1A"};
    static constexpr const char* kName = "ESAC1A";
    static constexpr std::array kStateNames{"vm_sensed", "lead_lag", "va", "ve", "rate_feedback"};

    double tr_s = 0, tb_s = 0, tc_s = 0, ka = 0, ta_s = 0, vamax = 0, vamin = 0, te_s = 0, kf = 0,
           tf_s = 0, kc = 0, kd = 0, ke = 0, e1 = 0, se1 = 0, e2 = 0, se2 = 0, vrmax = 0, vrmin = 0;

    // By compile(): the saturation fit. By initialize(): the voltage reference.
    detail::QuadraticSaturation saturation;
    double vref = 0.0;

    template <class V>
    void visit(V& v) {
        v("TR", tr_s, {"s", "voltage transducer time constant"}, ParamRule::kNonNegative);
        v("TB", tb_s, {"s", "lead-lag's lag time constant"}, ParamRule::kNonNegative);
        v("TC", tc_s, {"s", "lead-lag's lead time constant"}, ParamRule::kNonNegative);
        v("KA", ka, {"pu", "amplifier gain"}, ParamRule::kPositive);
        v("TA", ta_s, {"s", "amplifier time constant"}, ParamRule::kNonNegative);
        v("VAMAX", vamax, {"pu", "amplifier output maximum"});
        v("VAMIN", vamin, {"pu", "amplifier output minimum"});
        v("TE", te_s, {"s", "exciter time constant"}, ParamRule::kPositive);
        v("KF", kf, {"pu", "rate feedback gain"}, ParamRule::kNonNegative);
        v("TF", tf_s, {"s", "rate feedback time constant"}, ParamRule::kPositive);
        v("KC", kc, {"pu", "rectifier loading factor"}, ParamRule::kNonNegative);
        v("KD", kd, {"pu", "demagnetizing factor"}, ParamRule::kNonNegative);
        v("KE", ke, {"pu", "exciter field constant"});
        v("E1", e1, {"pu", "exciter voltage of the first saturation point"},
          ParamRule::kNonNegative);
        v("SE(E1)", se1, {"", "saturation at E1"}, ParamRule::kNonNegative);
        v("E2", e2, {"pu", "exciter voltage of the second saturation point"},
          ParamRule::kNonNegative);
        v("SE(E2)", se2, {"", "saturation at E2"}, ParamRule::kNonNegative);
        v("VRMAX", vrmax, {"pu", "regulator output maximum"});
        v("VRMIN", vrmin, {"pu", "regulator output minimum"});
    }
    const char* broken_rule(const DyrSite&) const {
        if (vamax < vamin) return "VAMAX < VAMIN";
        if (vrmax < vrmin) return "VRMAX < VRMIN";
        return nullptr;
    }

    void compile(const detail::PlantContext& at) {
        saturation = detail::fit_saturation(e1, se1, e2, se2, std::string(kName) + " " + at.name);
    }
    std::array<double, 5> time_constants_s() const { return {tr_s, tb_s, ta_s, te_s, tf_s}; }
    /// VA within VAMIN-VAMAX; VE >= 0 (the rectifier conducts one way).
    std::array<detail::WindupLimit, 2> windup_limits() const {
        return {{{2, vamin, vamax}, {3, 0.0, std::numeric_limits<double>::infinity()}}};
    }

    void initialize(
        double vf0, double ifd0, double vt0, double* x, const detail::LimitCheck& check) {
        // VE from EFD = VE FEX(KC IFD / VE), by Newton on VE (FEX is 1 when KC = 0).
        double ve = vf0;
        for (int it = 0; it < 50 && kc > 0.0; ++it) {
            const double h = 1e-7 * std::max(1.0, ve);
            auto r = [&](double v) { return v * detail::rectifier_fex(kc * ifd0 / v) - vf0; };
            const double step = r(ve) / ((r(ve + h) - r(ve - h)) / (2 * h));
            ve -= step;
            if (std::abs(step) < 1e-13) break;
        }
        const double vfe = kd * ifd0 + (ke + saturation(ve)) * ve;
        check("regulator output VR", vfe, vrmin, vrmax);
        check("amplifier output VA", vfe, vamin, vamax);
        const double verr = vfe / ka;
        x[0] = vt0;
        x[1] = verr;
        x[2] = vfe;
        x[3] = ve;
        x[4] = vfe;
        vref = verr + vt0;
    }
    /// Writes f[0 .. 5) and returns the field voltage.
    template <class S>
    S equations(const S* x, const S&, const S& vt, const S& xadifd, S* f) const {
        const S& ve = x[3];
        const S efd = field_voltage(ve, xadifd);
        const S vfe = kd * xadifd + (ke + saturation(ve)) * ve;
        const S vf = (kf / tf_s) * (vfe - x[4]);
        const S verr = vref - x[0] - vf;
        f[0] = vt - x[0];
        f[1] = verr - x[1];
        f[2] = ka * detail::lead_lag(verr, x[1], tc_s, tb_s) - x[2];
        f[3] = detail::clamped(x[2], vrmin, vrmax) - vfe;
        f[4] = vfe - x[4];
        return efd;
    }
    /// EFD = VE FEX(KC IFD / VE).
    template <class S>
    S field_voltage(const S& ve, const S& xadifd) const {
        if (kc == 0.0) return ve;
        return ve * detail::rectifier_fex(S(kc * xadifd / ve));
    }
};

}  // namespace packetgrid::phasor
