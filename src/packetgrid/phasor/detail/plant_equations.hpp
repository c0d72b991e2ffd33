// SPDX-License-Identifier: MIT
#pragma once

// The equations of one plant (machine, exciter, governor) as T x' = f(x, V), written once as
// a template on the scalar: evaluated on doubles in every Newton iteration and on Eigen's
// forward-mode dual numbers (AutoDiffScalar) when the Jacobian is refreshed, so the Jacobian
// is the equations' exact derivative. Each model's own equations are in its header of
// models/; this puts a plant's three together, dispatching by std::visit.
//
// Frames and units: the network's voltages Vr + jVi are system per unit; the machine's
// quantities are on its own base mBase; the injected current is scaled by mBase / SBASE.

#include <algorithm>
#include <array>
#include <cmath>
#include <tuple>
#include <utility>
#include <variant>

#include "packetgrid/phasor/dynamic_models.hpp"

namespace packetgrid::phasor::detail {

/// The most states and anti-windup limits a model of a variant has.
template <class Variant>
struct LargestModel;
template <class... Model>
struct LargestModel<std::variant<Model...>> {
    static constexpr int states = std::max({static_cast<int>(Model::kStateNames.size())...});
    static constexpr int windup_limits = std::max(
        {static_cast<int>(std::tuple_size_v<decltype(std::declval<Model>().windup_limits())>)...});
};

/// A plant's states at most: the largest machine's, exciter's and governor's together.
constexpr int kMaxPlantStates = LargestModel<MachineModel>::states +
                                LargestModel<ExciterModel>::states +
                                LargestModel<GovernorModel>::states;
/// And its unknowns: the states and the two parts of its bus voltage.
constexpr int kMaxPlantLocals = kMaxPlantStates + 2;
/// A plant's anti-windup limits at most.
constexpr int kMaxWindupLimits = LargestModel<MachineModel>::windup_limits +
                                 LargestModel<ExciterModel>::windup_limits +
                                 LargestModel<GovernorModel>::windup_limits;

/// A plant compiled for the solver: its models, their derived constants and the set-points
/// found by initialization (in the models), and the layout of its states.
struct CompiledPlant {
    PlantModel model;
    int bus = 0;           ///< bus row
    double scale = 1.0;    ///< mBase / SBASE
    double two_h_s = 0.0;  ///< M = 2H on mBase, s (0: an infinite bus or a static source)
    int n_states = 0;
    int exciter_first = 0, governor_first = 0;
    std::array<double, kMaxPlantStates> t_const{};  ///< T of T x' = f; 0 makes a state algebraic
    std::array<WindupLimit, kMaxWindupLimits> windup{};  ///< states indexed in the plant
    int n_windup = 0;
    bool in_service = true;
};

/// Quantities a plant reports at a solution (machine base except where named).
struct PlantMonitor {
    double pe = 0, qe = 0, tm = 0, vf = 0, xadifd = 0, te = 0;
};

/// A static source: its one algebraic state and its current.
template <class S>
void source_equations(const CompiledPlant& p,
                      const StaticSource& source,
                      const S* x,
                      const S& vr,
                      const S& vi,
                      S* f,
                      S& ir,
                      S& ii,
                      PlantMonitor* monitor) {
    source.equations(x, vr, vi, p.scale, f, ir, ii);
    if (monitor) *monitor = {source.p_pu, value_of(x[0]), 0.0, 0.0, 0.0, 0.0};
}

/// A synchronous machine with its exciter and governor. XadIfd is an explicit function of
/// the states and the voltage (the field voltage acts only through e'q's derivative), so the
/// exciter's output, which EXST1's and ESAC1A's rectifier terms make depend on IFD, follows
/// it in one pass.
template <class S, class Machine>
void source_equations(const CompiledPlant& p,
                      const Machine& machine,
                      const S* x,
                      const S& vr,
                      const S& vi,
                      S* f,
                      S& ir,
                      S& ii,
                      PlantMonitor* monitor) {
    using std::sqrt;
    const S vt = sqrt(vr * vr + vi * vi);
    const S& omega = x[1];
    const int g = p.governor_first, e = p.exciter_first;
    const S tm = std::visit([&](const auto& gov) { return gov.equations(x + g, omega, f + g); },
                            p.model.governor);
    const MachineTerms<S> m = machine.equations(x, vr, vi, tm, f);
    const S vf =
        std::visit([&](const auto& ex) { return ex.equations(x + e, omega, vt, m.xadifd, f + e); },
                   p.model.exciter);
    machine.add_field_voltage(vf, f);
    injected_current(x[0], m, p.scale, ir, ii);
    if (monitor) {
        monitor->pe = value_of(m.pe);
        monitor->qe = value_of(m.qe);
        monitor->tm = value_of(tm);
        monitor->vf = value_of(vf);
        monitor->xadifd = value_of(m.xadifd);
        monitor->te = value_of(m.te);
    }
}

/// The whole plant: f (n_states) and the current it injects into its bus (system base).
template <class S>
void plant_equations(const CompiledPlant& p,
                     const S* x,
                     const S& vr,
                     const S& vi,
                     S* f,
                     S& ir,
                     S& ii,
                     PlantMonitor* monitor = nullptr) {
    std::visit(
        [&](const auto& machine) { source_equations(p, machine, x, vr, vi, f, ir, ii, monitor); },
        p.model.machine);
}

}  // namespace packetgrid::phasor::detail
