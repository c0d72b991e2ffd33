// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <string_view>

#include "packetgrid/phasor/models/control_blocks.hpp"
#include "packetgrid/phasor/models/model_support.hpp"

namespace packetgrid::phasor {

/// PSS/E's IEEE type 1 speed governor IEEEG1, its high-pressure outputs K1, K3, K5, K7 on
/// this machine: a speed lead-lag K (1 + s T2) / (1 + s T1), a gate (rate Uc-Uo, anti-windup
/// PMIN-PMAX), four turbine lags T4-T7. A second (low-pressure) machine is not modelled (JBUS
/// and M must be 0; K2, K4, K6, K8 are not used).
struct Ieeeg1 {
    static constexpr std::array<std::string_view, 1> kDyrNames{"IEEEG1"};
    static constexpr const char* kName = "IEEEG1";
    static constexpr std::array kStateNames{"speed_lead_lag", "gate", "x4", "x5", "x6", "x7"};

    double jbus = 0, m = 0;
    double k = 0, t1_s = 0, t2_s = 0, t3_s = 0, uo = 0, uc = 0, pmax = 0, pmin = 0, t4_s = 0,
           k1 = 0, k2 = 0, t5_s = 0, k3 = 0, k4 = 0, t6_s = 0, k5 = 0, k6 = 0, t7_s = 0, k7 = 0,
           k8 = 0;

    // By initialize() and set_power_reference(): the load reference (gate position).
    double pref = 0.0;

    template <class V>
    void visit(V& v) {
        v("JBUS", jbus, {"", "bus of a second (low-pressure) machine; 0 or this bus"});
        v("M", m, {"", "machine id of the second machine; 0"});
        v("K", k, {"pu", "governor gain (1/R)"}, ParamRule::kNonNegative);
        v("T1", t1_s, {"s", "speed lead-lag's lag time constant"}, ParamRule::kNonNegative);
        v("T2", t2_s, {"s", "speed lead-lag's lead time constant"}, ParamRule::kNonNegative);
        v("T3", t3_s, {"s", "gate servo time constant"}, ParamRule::kPositive);
        v("Uo", uo, {"pu/s", "gate opening rate maximum"});
        v("Uc", uc, {"pu/s", "gate closing rate maximum (negative)"});
        v("PMAX", pmax, {"pu", "gate maximum"});
        v("PMIN", pmin, {"pu", "gate minimum"});
        v("T4", t4_s, {"s", "steam chest time constant"}, ParamRule::kNonNegative);
        v("K1", k1, {"", "high-pressure fraction after T4"});
        v("K2", k2, {"", "low-pressure fraction after T4 (not used)"});
        v("T5", t5_s, {"s", "second turbine section time constant"}, ParamRule::kNonNegative);
        v("K3", k3, {"", "high-pressure fraction after T5"});
        v("K4", k4, {"", "low-pressure fraction after T5 (not used)"});
        v("T6", t6_s, {"s", "third turbine section time constant"}, ParamRule::kNonNegative);
        v("K5", k5, {"", "high-pressure fraction after T6"});
        v("K6", k6, {"", "low-pressure fraction after T6 (not used)"});
        v("T7", t7_s, {"s", "fourth turbine section time constant"}, ParamRule::kNonNegative);
        v("K7", k7, {"", "high-pressure fraction after T7"});
        v("K8", k8, {"", "low-pressure fraction after T7 (not used)"});
    }
    const char* broken_rule(const DyrSite& at) const {
        if ((jbus != 0.0 && jbus != at.bus) || m != 0.0)
            return "a second (low-pressure) machine JBUS, M is not modelled; set both to 0";
        if (pmax < pmin) return "PMAX < PMIN";
        if (uo < uc) return "Uo < Uc";
        if (k1 + k3 + k5 + k7 <= 0.0) return "K1 + K3 + K5 + K7 must be positive";
        return nullptr;
    }

    void compile(const detail::PlantContext&) {}
    /// The gate's equation is written as its rate (T = 1 with the rate clamped), so that the
    /// rate limits Uc, Uo apply to it.
    std::array<double, 6> time_constants_s() const { return {t1_s, 1.0, t4_s, t5_s, t6_s, t7_s}; }
    std::array<detail::WindupLimit, 1> windup_limits() const { return {{{1, pmin, pmax}}}; }

    void initialize(double tm0, double* x, const detail::LimitCheck& check) {
        const double gv = tm0 / (k1 + k3 + k5 + k7);
        check("gate position", gv, pmin, pmax);
        x[0] = 0.0;
        for (int j = 1; j < 6; ++j) x[j] = gv;
        pref = gv;
    }
    /// The load reference that settles at `p_pu` (machine base) with no speed error.
    void set_power_reference(double p_pu) { pref = p_pu / (k1 + k3 + k5 + k7); }
    /// Writes f[0 .. 6) and returns the mechanical torque.
    template <class S>
    S equations(const S* x, const S& omega, S* f) const {
        const S tm = k1 * x[2] + k3 * x[3] + k5 * x[4] + k7 * x[5];
        const S dw = omega - 1.0;
        const S speed_term = k * detail::lead_lag(dw, x[0], t2_s, t1_s);
        f[0] = dw - x[0];
        f[1] = detail::clamped(S((pref - speed_term - x[1]) / t3_s), uc, uo);
        f[2] = x[1] - x[2];
        f[3] = x[2] - x[3];
        f[4] = x[3] - x[4];
        f[5] = x[4] - x[5];
        return tm;
    }
};

}  // namespace packetgrid::phasor
