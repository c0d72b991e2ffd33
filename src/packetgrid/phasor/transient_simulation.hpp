// SPDX-License-Identifier: MIT
#pragma once

// Transient stability in the phasor domain (RMS, positive sequence), as ANDES, PSS/E and the
// paper's ePHASORSIM do it: the DAE  T x' = f(x, y), 0 = g(x, y)  of the machines, exciters
// and governors (x) and the network's bus voltages (y), stepped at a fixed step by the
// implicit trapezoidal rule, each step's nonlinear equations solved by Newton's method with
// the exact sparse Jacobian factored by KLU. The factorization is kept across iterations and
// steps (a chord Newton) and refreshed only when Newton slows, after an event, or when the
// step changes. Every state starts from the AC power flow in steady state. docs/dynamics.md
// has the equations, the conventions and what was validated against what.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "packetgrid/grid/case.hpp"
#include "packetgrid/phasor/dynamic_models.hpp"

namespace packetgrid::phasor {

/// How the case's loads (Pd + jQd at the power-flow voltage V0) behave in time: fractions of
/// constant impedance (Z), constant current (I) and constant power (P), each triple summing
/// to 1. The default, all impedance, is what ANDES and the PSS/E benchmarks use.
struct LoadModel {
    double p_z = 1.0, p_i = 0.0, p_p = 0.0;
    double q_z = 1.0, q_i = 0.0, q_p = 0.0;
    /// Below this voltage (pu) the constant-power part turns into a constant impedance, as
    /// PSS/E's PQBRAK does, so that a deep fault does not ask a load for infinite current.
    double constant_power_floor_pu = 0.7;

    /// Throws core::ConfigError naming the fraction that is out of [0, 1] or a triple that
    /// does not sum to 1.
    void validate() const;
    bool all_impedance() const { return p_z == 1.0 && q_z == 1.0; }
};

/// Reads "z" or "zip:PZ,PI,PP[,QZ,QI,QP]" (Q's fractions default to P's). Throws
/// core::ConfigError naming `what` (the flag or key) and the fault.
LoadModel parse_load_model(const std::string& text, const std::string& what);

struct TransientOptions {
    /// Integration step, s. ANDES's default is 1/30 s; PSS/E's studies use a half cycle.
    double step_s = 1.0 / 120.0;
    /// Newton stops when the largest update of a step (per unit, rad) is below this.
    double newton_tolerance = 1e-8;
    /// Newton iterations allowed for one step, with the Jacobian refreshed at least once.
    int max_newton_iterations = 25;
    /// A step whose chord iterations have not converged after this many refreshes the
    /// Jacobian at the current point.
    int refresh_after_iterations = 4;
    LoadModel loads;
    /// Nominal frequency, Hz (the RAW header's BASFRQ).
    double frequency_hz = 60.0;
    /// Load frequency sensitivity D_L, % of load per % of frequency, on the centre-of-inertia
    /// speed of the step before (a one-step lag keeps the Jacobian sparse: the term would
    /// otherwise tie every load to every machine). 0, as ANDES and PSS/E's benchmarks, by
    /// default; the engine passes its [grid] load_damping.
    double load_damping = 0.0;
    /// Solve the initial power flow with the machines' reactive limits (MATPOWER's
    /// ENFORCE_Q_LIMS); a static source found at a limit starts held there. Off by default,
    /// as in ANDES; the engine turns it on.
    bool enforce_q_limits = false;

    /// Throws core::ConfigError naming the field and the rule it breaks.
    void validate() const;
};

/// A disturbance at an exact time.
struct Event {
    enum class Kind { kToggleBranch, kTripBranch, kFaultOn, kFaultOff, kTripGenerator, kLoadStep };
    Kind kind = Kind::kTripBranch;
    double t_s = 0.0;
    int branch = -1;                ///< row in Case::branches (branch events)
    int bus = -1;                   ///< bus row (faults, load steps)
    int generator = -1;             ///< row in Case::generators (generator trips)
    double r_pu = 0.0, x_pu = 0.0;  ///< fault impedance, system base
    double delta_mw = 0.0;          ///< load step (positive: more load)
    std::string label;              ///< for the event log ("trip branch 8-9 '2'")
};

/// What the solver did, for summary.json.
struct SolverStats {
    long steps = 0;
    long newton_iterations = 0;
    long jacobian_refreshes = 0;
    long limit_changes = 0;  ///< states that reached or left an anti-windup limit
    int events = 0;
    int unknowns = 0;
    long jacobian_nonzeros = 0;
};

class TransientSimulation {
  public:
    /// Solves the AC power flow of `c` and initializes every plant in steady state. Throws
    /// core::ConfigError when the power flow does not converge, when a plant's initial point
    /// violates one of its limits (naming the plant, the model and the limit), or when the
    /// models leave the system outside steady state; core::SolverError for a singular network.
    /// `injection_mw` (per bus row, generation-positive, may be empty) are constant-power
    /// injections present in the power flow and kept as such in time (a VPP, a renewable
    /// plant); set_injection_mw changes them.
    TransientSimulation(const grid::Case& c,
                        const DynamicModels& models,
                        const TransientOptions& options,
                        const std::vector<double>& injection_mw = {});
    ~TransientSimulation();
    TransientSimulation(const TransientSimulation&) = delete;
    TransientSimulation& operator=(const TransientSimulation&) = delete;

    /// Schedules an event (t_s > the current time). Throws core::ConfigError for an event in
    /// the past or naming nothing in the case.
    void add_event(const Event& e);
    /// Steps to `t_s`, applying events at their exact times (the step before an event is
    /// shortened to land on it; after it the algebraic variables are solved again at the same
    /// time). `on_sample` is called after every step and after every event's re-solution.
    /// Throws core::SolverError when Newton fails: the time, the step, the largest mismatch
    /// and the equation it is in.
    void advance_to(double t_s, const std::function<void()>& on_sample = {});

    /// Applies events now, at time_s(), and solves the network again once.
    void apply_now(const std::vector<Event>& events);
    /// A bus's constant-power injection, MW (held until changed).
    void set_injection_mw(int bus_row, double p_mw);
    /// A machine's governor load reference as the power it settles at with no speed error,
    /// MW (its torque when it has no governor).
    void set_power_reference_mw(int m, double p_mw);

    double time_s() const;
    const SolverStats& stats() const;
    /// Events applied so far, in order, with their times.
    const std::vector<Event>& applied_events() const;

    // Machines, in DYR order of their machine records.
    int machine_count() const;
    const std::string& machine_name(int m) const;  ///< "<bus>_<id>"
    int machine_generator(int m) const;            ///< row in Case::generators
    double delta_rad(int m) const;
    double omega_pu(int m) const;
    double pe_mw(int m) const;  ///< electrical power, system MW
    double qe_mvar(int m) const;
    double pm_mw(int m) const;   ///< mechanical torque times mBase (its power at 1 pu speed)
    double efd_pu(int m) const;  ///< field voltage, machine base
    bool machine_in_service(int m) const;

    /// Inertia 2 H mBase of a machine, MW s (0 for an infinite bus): the weight of its speed
    /// in a centre-of-inertia frequency.
    double inertia_mws(int m) const;

    // Buses, in case order.
    int bus_count() const;
    double vm_pu(int bus_row) const;
    double va_rad(int bus_row) const;
    /// Active power a bus's loads draw now (their constant-impedance, -current and -power
    /// parts at the present voltage, and the frequency term), MW.
    double load_mw(int bus_row) const;
    /// Active power of a bus's shunts (Gs) now, MW consumed.
    double shunt_mw(int bus_row) const;
    /// From-end active power of a branch, MW (0 when out of service).
    double branch_flow_mw(int branch) const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace packetgrid::phasor
