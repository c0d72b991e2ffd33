// SPDX-License-Identifier: MIT
#pragma once

// What the dynamic models of this folder share: the rule of a DYR parameter in a model's
// field list, the site a DYR record is bound at, the plant a model is compiled for, the
// steady state a machine starts from, anti-windup limits, and the refusal of an initial point
// outside a limit. docs/dynamics.md, "Adding a model", says where a model uses each.
//
// A model's field list is core/fields.hpp's idiom with a rule per parameter: its visit(v)
// calls v(name, field, core::FieldInfo{unit, doc}, rule) for each DYR parameter in PSS/E's
// order, so the order of the calls is the position in the record.

#include <complex>
#include <string>

#include "packetgrid/core/fields.hpp"
#include "packetgrid/grid/case.hpp"

namespace packetgrid::phasor {

/// The range a DYR parameter must lie in: what the model's equations need (a time constant
/// that divides, a gain that must not vanish).
enum class ParamRule { kAny, kPositive, kNonNegative };

/// The text of a rule in refusals and docs: "", ">0", ">=0".
const char* rule_text(ParamRule rule);

/// Whether `v` obeys `rule` (NaN breaks every rule but kAny).
bool obeys(double v, ParamRule rule);

/// Where a DYR record is bound: the bus it names and the case's generator there, for the
/// rules of a model that look beyond its parameters.
struct DyrSite {
    int bus = 0;
    const grid::Generator& generator;
};

namespace detail {

using Complex = std::complex<double>;

/// What a model is compiled for: its generator, the case's nominal frequency and the
/// plant's name (for messages).
struct PlantContext {
    const grid::Generator& generator;
    double frequency_hz = 60.0;
    const std::string& name;
};

/// A state held between limits with anti-windup (the state stops at the limit): its index
/// (in its model while the model lays it out, in the plant once compiled) and the limits.
struct WindupLimit {
    int state = 0;
    double lo = 0.0, hi = 0.0;
};

/// The steady state a machine starts from: terminal voltage `v` and delivered power `s`
/// (system pu, generation-positive), `scale` = mBase / SBASE, and the terminal current on
/// the machine base.
struct TerminalState {
    Complex v, s;
    double scale = 1.0;
    Complex current;
};

/// What a machine's initialization hands its exciter and governor, machine base: the field
/// voltage, the field current XadIfd, the mechanical torque.
struct MachineSetpoint {
    double vf = 0.0, ifd = 0.0, tm = 0.0;
};

/// Refuses an initial point outside a limit, naming the plant, the DYR line of its record
/// and the model.
class LimitCheck {
  public:
    LimitCheck(const std::string& plant, int line, const char* model)
        : plant_(plant), line_(line), model_(model) {}
    /// Throws core::ConfigError when `v` lies outside [lo, hi] by more than rounding: "the
    /// power flow asks more of it than its limits allow".
    void operator()(const char* what, double v, double lo, double hi) const;

  private:
    const std::string& plant_;
    int line_;
    const char* model_;
};

}  // namespace detail
}  // namespace packetgrid::phasor
