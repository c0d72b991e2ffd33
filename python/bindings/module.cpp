// SPDX-License-Identifier: MIT
// packetgrid._core: the C++ engine for packetgrid/__init__.py, which holds the Python API
// (docs/python.md). Every call that runs the engine releases the GIL.

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "errors.hpp"
#include "fleet.hpp"
#include "packetgrid/core/version.hpp"
#include "packetgrid/sim/engine.hpp"
#include "power_flow.hpp"
#include "scenario_run.hpp"

PYBIND11_MODULE(_core, m) {
    m.doc() = "packetgrid's C++ engine (use the packetgrid package, not this module).";
    m.attr("__version__") = packetgrid::core::kVersion;
    // pybind11 finds NumPy's C API on first use, in a function-local static whose
    // initialization lets the GIL go: two runs ending at once in two threads would deadlock
    // there (one holding the GIL, waiting for the static; the other inside it, waiting for the
    // GIL). Done here, once, at import.
    pybind11::array_t<double> warm_doubles(0);
    pybind11::array_t<std::int64_t> warm_counts(0);
    packetgrid::python::register_errors(m);
    packetgrid::python::register_scenario_run(m);
    packetgrid::python::register_fleet(m);
    packetgrid::python::register_power_flow(m);
    m.def("vpp_seed", &packetgrid::sim::vpp_seed, pybind11::arg("seed"), pybind11::arg("index"),
          "The seed of a scenario's VPP number `index` (each VPP has random streams of its own).");
}
