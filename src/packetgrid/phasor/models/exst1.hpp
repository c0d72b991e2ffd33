// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <string_view>

#include "packetgrid/phasor/models/control_blocks.hpp"
#include "packetgrid/phasor/models/model_support.hpp"

namespace packetgrid::phasor {

/// IEEE type ST1A (PSS/E's EXST1, a potential-source static exciter): VI clamped to
/// VIMIN-VIMAX; EFD = VR clamped to VT VRMIN .. VT VRMAX - KC IFD; rate feedback on EFD.
struct Exst1 {
    static constexpr std::array<std::string_view, 1> kDyrNames{"EXST1"};
    static constexpr const char* kName = "EXST1";
    static constexpr std::array kStateNames{"vm_sensed", "lead_lag", "vr", "rate_feedback"};

    double tr_s = 0, vimax = 0, vimin = 0, tc_s = 0, tb_s = 0, ka = 0, ta_s = 0, vrmax = 0,
           vrmin = 0, kc = 0, kf = 0, tf_s = 0;

    // By initialize(): the voltage reference.
    double vref = 0.0;

    template <class V>
    void visit(V& v) {
        v("TR", tr_s, {"s", "voltage transducer time constant"}, ParamRule::kNonNegative);
        v("VIMAX", vimax, {"pu", "error signal maximum"});
        v("VIMIN", vimin, {"pu", "error signal minimum"});
        v("TC", tc_s, {"s", "lead-lag's lead time constant"}, ParamRule::kNonNegative);
        v("TB", tb_s, {"s", "lead-lag's lag time constant"}, ParamRule::kNonNegative);
        v("KA", ka, {"pu", "regulator gain"}, ParamRule::kPositive);
        v("TA", ta_s, {"s", "regulator time constant"}, ParamRule::kNonNegative);
        v("VRMAX", vrmax, {"pu", "field voltage maximum per pu terminal voltage"});
        v("VRMIN", vrmin, {"pu", "field voltage minimum per pu terminal voltage"});
        v("KC", kc, {"pu", "rectifier loading factor"}, ParamRule::kNonNegative);
        v("KF", kf, {"pu", "rate feedback gain"}, ParamRule::kNonNegative);
        v("TF", tf_s, {"s", "rate feedback time constant"}, ParamRule::kPositive);
    }
    const char* broken_rule(const DyrSite&) const {
        if (vimax < vimin) return "VIMAX < VIMIN";
        if (vrmax < vrmin) return "VRMAX < VRMIN";
        return nullptr;
    }

    void compile(const detail::PlantContext&) {}
    std::array<double, 4> time_constants_s() const { return {tr_s, tb_s, ta_s, tf_s}; }
    std::array<detail::WindupLimit, 0> windup_limits() const { return {}; }

    void initialize(
        double vf0, double ifd0, double vt0, double* x, const detail::LimitCheck& check) {
        check("field voltage EFD", vf0, vt0 * vrmin, vt0 * vrmax - kc * ifd0);
        const double vi = vf0 / ka;
        check("error signal VI", vi, vimin, vimax);
        x[0] = vt0;
        x[1] = vi;
        x[2] = vf0;
        x[3] = vf0;
        vref = vi + vt0;
    }
    /// Writes f[0 .. 4) and returns the field voltage.
    template <class S>
    S equations(const S* x, const S&, const S& vt, const S& xadifd, S* f) const {
        using detail::value_of;
        const S efd = detail::clamped(x[2], value_of(vt) * vrmin,
                                      value_of(vt) * vrmax - kc * value_of(xadifd));
        const S vfb = (kf / tf_s) * (efd - x[3]);
        const S vi = detail::clamped(S(vref - x[0] - vfb), vimin, vimax);
        f[0] = vt - x[0];
        f[1] = vi - x[1];
        f[2] = ka * detail::lead_lag(vi, x[1], tc_s, tb_s) - x[2];
        f[3] = efd - x[3];
        return efd;
    }
};

}  // namespace packetgrid::phasor
