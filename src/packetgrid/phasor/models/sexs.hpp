// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <string_view>

#include "packetgrid/phasor/models/control_blocks.hpp"
#include "packetgrid/phasor/models/model_support.hpp"

namespace packetgrid::phasor {

/// PSS/E's simplified excitation system SEXS: a lead-lag (TA/TB, TB) and a gain K with the
/// lag TE, its output EFD held within EMIN-EMAX (anti-windup).
struct Sexs {
    static constexpr std::array<std::string_view, 1> kDyrNames{"SEXS"};
    static constexpr const char* kName = "SEXS";
    static constexpr std::array kStateNames{"lead_lag", "efd"};

    double ta_tb = 0, tb_s = 0, k = 0, te_s = 0, emin = 0, emax = 0;

    // By initialize(): the voltage reference.
    double vref = 0.0;

    template <class V>
    void visit(V& v) {
        v("TA/TB", ta_tb, {"", "lead over lag time constant"}, ParamRule::kNonNegative);
        v("TB", tb_s, {"s", "lag time constant"}, ParamRule::kNonNegative);
        v("K", k, {"pu", "gain"}, ParamRule::kPositive);
        v("TE", te_s, {"s", "exciter time constant"}, ParamRule::kNonNegative);
        v("EMIN", emin, {"pu", "field voltage minimum"});
        v("EMAX", emax, {"pu", "field voltage maximum"});
    }
    const char* broken_rule(const DyrSite&) const {
        if (emax < emin) return "EMAX < EMIN";
        return nullptr;
    }

    void compile(const detail::PlantContext&) {}
    std::array<double, 2> time_constants_s() const { return {tb_s, te_s}; }
    std::array<detail::WindupLimit, 1> windup_limits() const { return {{{1, emin, emax}}}; }

    void initialize(double vf0, double, double vt0, double* x, const detail::LimitCheck& check) {
        check("field voltage EFD", vf0, emin, emax);
        const double verr = vf0 / k;
        x[0] = verr;
        x[1] = vf0;
        vref = verr + vt0;
    }
    /// Writes f[0 .. 2) and returns the field voltage.
    template <class S>
    S equations(const S* x, const S&, const S& vt, const S&, S* f) const {
        const S verr = vref - vt;
        f[0] = verr - x[0];
        f[1] = k * detail::lead_lag(verr, x[0], ta_tb * tb_s, tb_s) - x[1];
        return x[1];
    }
};

}  // namespace packetgrid::phasor
