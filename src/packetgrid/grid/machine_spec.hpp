// SPDX-License-Identifier: MIT
#pragma once

// A machine of the engine's grid models (GridDynamics, phasor::AcGridDynamics): the case
// generator it stands for and its dynamic data ([[grid.machine]], docs/scenario.md).

#include "packetgrid/core/fields.hpp"

namespace packetgrid::grid {

/// One machine's dynamic data, on its own base (mBase of the case).
struct MachineParams {
    /// Inertia constant H, s. ANDES' default M = 2H = 6; our internal default is 5.
    double h_s = 5.0;
    /// Damping D, pu power per pu speed. Non-zero by default: with D = 0 the DC-classical
    /// model keeps inter-area swings undamped (docs/grid.md, "Damping").
    double d_pu = 2.0;
    /// Transient reactance x'd, pu.
    double xd_pu = 0.3;
    /// Droop R, pu speed per pu power.
    double r_pu = 0.05;
    /// TGOV1 time constants T1 (valve), T2/T3 (turbine lead-lag), s (Kundur file values).
    double t1_s = 0.5;
    double t2_s = 2.1;
    double t3_s = 7.0;
    /// TGOV1 turbine damping Dt, pu.
    double dt_pu = 0.0;

    template <class V>
    void visit(V& v) {
        v("h_s", h_s, {"s", "inertia constant H"});
        v("d_pu", d_pu, {"pu", "damping D"});
        v("xd_pu", xd_pu, {"pu", "transient reactance x'd"});
        v("r_pu", r_pu, {"pu", "droop R"});
        v("t1_s", t1_s, {"s", "TGOV1 valve time constant T1"});
        v("t2_s", t2_s, {"s", "TGOV1 turbine lead T2"});
        v("t3_s", t3_s, {"s", "TGOV1 turbine lag T3"});
        v("dt_pu", dt_pu, {"pu", "TGOV1 turbine damping Dt"});
        // Physical ranges, wide around real machines (H 2-10 s, R 0.03-0.1 pu): below
        // H = 0.1 s or R = 1e-3 pu the swing and governor equations are too stiff for the
        // explicit RK4 step (up to 0.1 s) and the run would diverge.
        PG_RULE(v, h_s, h_s >= 0.1 && h_s <= 1e4);
        PG_RULE(v, d_pu, d_pu >= 0.0 && d_pu <= 1e3);
        PG_RULE(v, xd_pu, xd_pu > 0.0 && xd_pu <= 100.0);
        PG_RULE(v, r_pu, r_pu >= 1e-3 && r_pu <= 10.0);
        PG_RULE(v, t1_s, t1_s >= 1e-3 && t1_s <= 1e4);
        PG_RULE(v, t3_s, t3_s >= 1e-3 && t3_s <= 1e4);
        PG_RULE(v, t2_s, t2_s >= 0.0 && t2_s <= t3_s);
        PG_RULE(v, dt_pu, dt_pu >= 0.0 && dt_pu <= 1e3);
    }
    bool is_valid(core::Refusal* why = nullptr) const { return core::check_rules(*this, why); }
};

/// A named machine: the case generator row it stands for and its parameters.
struct MachineSpec {
    int generator = 0;  ///< row in Case::generators
    MachineParams params;
};

}  // namespace packetgrid::grid
