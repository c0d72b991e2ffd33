// SPDX-License-Identifier: MIT
#pragma once

// The steady-state grid tools as the CLI's pf and opf have them: packetgrid.pf, .opf.

#include <pybind11/pybind11.h>

namespace packetgrid::python {

/// Registers pf and opf in `m`.
void register_power_flow(pybind11::module_& m);

}  // namespace packetgrid::python
