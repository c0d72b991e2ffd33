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

/// Classical machine (PSS/E's GENCLS): a constant voltage E' behind the source reactance ZX
/// of the RAW generator record. H = 0 makes it an infinite bus (fixed angle and speed), as
/// in PSS/E. It has no field winding, so it takes no exciter.
struct Gencls {
    static constexpr std::array<std::string_view, 1> kDyrNames{"GENCLS"};
    static constexpr const char* kName = "GENCLS";
    static constexpr std::array kStateNames{"delta", "omega"};
    static constexpr bool kHasFieldWinding = false;

    double h_s = 0.0, d_pu = 0.0;

    // From the generator record (ZSORCE) and the case, by compile().
    double ra = 0.0, xs = 0.0, omega_base = 0.0;
    // Found by initialize(): the internal voltage E', held.
    double e1q = 0.0;

    template <class V>
    void visit(V& v) {
        v("H", h_s, {"s", "inertia constant (0: an infinite bus)"}, ParamRule::kNonNegative);
        v("D", d_pu, {"pu", "speed damping"}, ParamRule::kNonNegative);
    }
    const char* broken_rule(const DyrSite& at) const {
        if (!(at.generator.zsource_x_pu > 0.0))
            return "GENCLS needs the generator's source reactance ZX > 0 (RAW generator "
                   "record); this case gives none";
        return nullptr;
    }

    void compile(const detail::PlantContext& at) {
        ra = at.generator.zsource_r_pu;
        xs = at.generator.zsource_x_pu;
        omega_base = 2.0 * std::numbers::pi * at.frequency_hz;
    }
    std::array<double, 2> time_constants_s() const { return {1.0, h_s > 0.0 ? 2.0 * h_s : 1.0}; }
    std::array<detail::WindupLimit, 0> windup_limits() const { return {}; }
    double inertia_2h_s() const { return 2.0 * h_s; }

    detail::MachineSetpoint initialize(const detail::TerminalState& at,
                                       double* x,
                                       const detail::LimitCheck&) {
        const detail::Complex& it = at.current;
        const detail::Complex e = at.v + detail::Complex(ra, xs) * it;
        x[0] = std::arg(e);
        x[1] = 1.0;
        e1q = std::abs(e);
        const double tm0 = (at.v * std::conj(it)).real() + ra * std::norm(it);
        return {e1q, e1q, tm0};
    }

    template <class S>
    detail::MachineTerms<S> equations(
        const S* x, const S& vr, const S& vi, const S& tm, S* f) const {
        detail::MachineTerms<S> m;
        detail::to_rotor_frame(x[0], vr, vi, m);
        detail::stator(detail::constant_like(vr, e1q), detail::constant_like(vr, 0.0), ra, xs, m);
        detail::swing(x[1], tm, m.te, h_s, d_pu, omega_base, vr, f);
        m.xadifd = detail::constant_like(vr, e1q);
        return m;
    }
    template <class S>
    void add_field_voltage(const S&, S*) const {}
};

}  // namespace packetgrid::phasor
