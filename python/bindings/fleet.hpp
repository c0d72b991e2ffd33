// SPDX-License-Identifier: MIT
#pragma once

// The PEM fleet behind its coordinator as a steppable object, for a controller written in
// Python: packetgrid.Fleet.

#include <pybind11/pybind11.h>

namespace packetgrid::python {

/// Registers Fleet and Report in `m`.
void register_fleet(pybind11::module_& m);

}  // namespace packetgrid::python
