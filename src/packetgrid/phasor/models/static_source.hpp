// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <cmath>
#include <complex>
#include <string_view>

#include "packetgrid/phasor/models/control_blocks.hpp"
#include "packetgrid/phasor/models/model_support.hpp"

namespace packetgrid::phasor {

/// A generator without dynamics (a renewable plant in the engine): it holds its power-flow
/// active power and, by reactive power within [Qmin, Qmax], its bus voltage, as a PV bus of
/// the power flow does; at a reactive limit it holds the limit instead. No DYR record reads
/// into it and it takes no exciter or governor.
struct StaticSource {
    static constexpr std::array<std::string_view, 0> kDyrNames{};
    static constexpr const char* kName = "static source";
    static constexpr std::array kStateNames{"q"};
    static constexpr bool kHasFieldWinding = false;

    // By compile(): the generator's reactive limits, mBase pu.
    double q_min_pu = 0.0, q_max_pu = 0.0;
    // By initialize(): the active power it holds (mBase pu) and the voltage it holds (pu).
    double p_pu = 0.0, v_set_pu = 1.0;

    void compile(const detail::PlantContext& at) {
        q_min_pu = at.generator.qmin_mvar / at.generator.mbase_mva;
        q_max_pu = at.generator.qmax_mvar / at.generator.mbase_mva;
    }
    /// One algebraic state: the reactive power q that holds the voltage.
    std::array<double, 1> time_constants_s() const { return {0.0}; }
    std::array<detail::WindupLimit, 1> windup_limits() const { return {{{0, q_min_pu, q_max_pu}}}; }
    double inertia_2h_s() const { return 0.0; }

    detail::MachineSetpoint initialize(const detail::TerminalState& at,
                                       double* x,
                                       const detail::LimitCheck& check) {
        p_pu = at.s.real() / at.scale;
        v_set_pu = std::abs(at.v);
        x[0] = at.s.imag() / at.scale;
        check("reactive power (mBase pu)", x[0], q_min_pu, q_max_pu);
        return {};
    }

    /// f[0] = v_set - V while q is inside its limits, and the injected current (system base)
    /// I = conj(S / V) = (P - jq)(vr + jvi) / |V|^2.
    template <class S>
    void equations(const S* x, const S& vr, const S& vi, double scale, S* f, S& ir, S& ii) const {
        using std::sqrt;
        const S vt = sqrt(vr * vr + vi * vi);
        const S v2 = vr * vr + vi * vi;
        f[0] = v_set_pu - vt;
        ir = scale * (p_pu * vr + x[0] * vi) / v2;
        ii = scale * (p_pu * vi - x[0] * vr) / v2;
    }
};

}  // namespace packetgrid::phasor
