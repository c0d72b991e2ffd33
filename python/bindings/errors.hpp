// SPDX-License-Identifier: MIT
#pragma once

// packetgrid's exceptions as Python's: core::ConfigError becomes packetgrid.ScenarioError (a
// ValueError) with the refusal's facts as attributes, core::IoError packetgrid.IoError (an
// OSError; FileNotFoundError's message for a file that is not there), core::SolverError
// packetgrid.SolverError (a RuntimeError), core::Interrupted KeyboardInterrupt.

#include <pybind11/pybind11.h>

namespace packetgrid::python {

/// Creates the exception classes in `m` and registers the translator.
void register_errors(pybind11::module_& m);

}  // namespace packetgrid::python
