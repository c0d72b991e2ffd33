// SPDX-License-Identifier: MIT
#pragma once

// The scenario and its run as the Python front sees them (packetgrid/__init__.py wraps them):
// a loaded scenario, run(), the outputs' files and the timeseries as NumPy arrays.

#include <pybind11/pybind11.h>

namespace packetgrid::python {

/// Registers Scenario, run and write_outputs in `m`.
void register_scenario_run(pybind11::module_& m);

}  // namespace packetgrid::python
