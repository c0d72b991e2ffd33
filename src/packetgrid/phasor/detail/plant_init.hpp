// SPDX-License-Identifier: MIT
#pragma once

#include <complex>
#include <string>

#include "packetgrid/grid/case.hpp"
#include "packetgrid/phasor/detail/plant_equations.hpp"

namespace packetgrid::phasor::detail {

/// Lays out a plant's states (machine, exciter, governor) and has each model compute its
/// derived constants (GENROU's flux coefficients, the saturation fits). Throws
/// core::ConfigError for parameters the equations cannot take (a saturation fit through two
/// equal points).
CompiledPlant compile_plant(const PlantModel& model, const grid::Case& c, double frequency_hz);

/// Puts the plant in steady state at terminal voltage `v` (system pu) delivering `s`
/// (system pu, generation-positive): the machine from them, the exciter backward from the
/// field voltage, the governor from the torque. Writes its n_states states to `x` and sets
/// the models' set-points (voltage and load references, the field voltage and torque a
/// machine without exciter or governor holds). Throws core::ConfigError naming the plant,
/// the model and the limit when the steady state lies outside one.
void initialize_plant(CompiledPlant& p, std::complex<double> v, std::complex<double> s, double* x);

/// A name for state `k` of the plant ("GENROU.e1q"), for messages.
std::string state_name(const CompiledPlant& p, int k);

}  // namespace packetgrid::phasor::detail
