// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <string_view>

#include "packetgrid/phasor/models/control_blocks.hpp"
#include "packetgrid/phasor/models/model_support.hpp"

namespace packetgrid::phasor {

/// Steam turbine-governor TGOV1 as ANDES has it: a valve with input (pref - (omega - 1)) / R
/// and the lag T1 (anti-windup VMIN-VMAX), a turbine lead-lag T2/T3, torque = lead-lag
/// output - Dt (omega - 1).
struct Tgov1 {
    static constexpr std::array<std::string_view, 1> kDyrNames{"TGOV1"};
    static constexpr const char* kName = "TGOV1";
    static constexpr std::array kStateNames{"valve", "turbine"};

    double r_pu = 0, t1_s = 0, vmax = 0, vmin = 0, t2_s = 0, t3_s = 0, dt = 0;

    // By initialize() and set_power_reference(): the load reference.
    double pref = 0.0;

    template <class V>
    void visit(V& v) {
        v("R", r_pu, {"pu", "droop"}, ParamRule::kPositive);
        v("T1", t1_s, {"s", "valve time constant"}, ParamRule::kNonNegative);
        v("VMAX", vmax, {"pu", "valve maximum"});
        v("VMIN", vmin, {"pu", "valve minimum"});
        v("T2", t2_s, {"s", "turbine lead time constant"}, ParamRule::kNonNegative);
        v("T3", t3_s, {"s", "turbine lag time constant"}, ParamRule::kNonNegative);
        v("Dt", dt, {"pu", "turbine damping"}, ParamRule::kNonNegative);
    }
    const char* broken_rule(const DyrSite&) const {
        if (vmax < vmin) return "VMAX < VMIN";
        return nullptr;
    }

    void compile(const detail::PlantContext&) {}
    std::array<double, 2> time_constants_s() const { return {t1_s, t3_s}; }
    std::array<detail::WindupLimit, 1> windup_limits() const { return {{{0, vmin, vmax}}}; }

    void initialize(double tm0, double* x, const detail::LimitCheck& check) {
        check("valve position", tm0, vmin, vmax);
        x[0] = tm0;
        x[1] = tm0;
        pref = tm0 * r_pu;
    }
    /// The load reference that settles at `p_pu` (machine base) with no speed error.
    void set_power_reference(double p_pu) { pref = p_pu * r_pu; }
    /// Writes f[0 .. 2) and returns the mechanical torque.
    template <class S>
    S equations(const S* x, const S& omega, S* f) const {
        const S tm = detail::lead_lag(x[0], x[1], t2_s, t3_s) - dt * (omega - 1.0);
        const S dw = omega - 1.0;
        f[0] = (pref - dw) / r_pu - x[0];
        f[1] = x[0] - x[1];
        return tm;
    }
};

}  // namespace packetgrid::phasor
