// SPDX-License-Identifier: MIT
#include "power_flow.hpp"

#include <fmt/format.h>
#include <pybind11/numpy.h>
#include <pybind11/stl/filesystem.h>

#include <optional>

#include "packetgrid/control/dc_opf.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/grid/power_flow.hpp"
#include "packetgrid/grid/psse_raw_reader.hpp"

namespace py = pybind11;
namespace fs = std::filesystem;

namespace packetgrid::python {

namespace {

template <class T, class F>
py::array_t<T> column(std::size_t n, F&& value) {
    py::array_t<T> a(static_cast<py::ssize_t>(n));
    auto v = a.template mutable_unchecked<1>();
    for (std::size_t i = 0; i < n; ++i) v(static_cast<py::ssize_t>(i)) = value(i);
    return a;
}

py::dict bus_table(const grid::Case& c,
                   const std::vector<double>& vm,
                   const std::vector<double>& va) {
    py::dict bus;
    bus["bus"] =
        column<std::int64_t>(c.buses.size(), [&](std::size_t i) { return c.buses[i].number; });
    bus["vm_pu"] = column<double>(c.buses.size(), [&](std::size_t i) { return vm[i]; });
    bus["va_deg"] = column<double>(c.buses.size(), [&](std::size_t i) { return va[i]; });
    return bus;
}

py::dict branch_table(const grid::Case& c, const std::vector<double>& pf) {
    py::dict br;
    const std::size_t n = c.branches.size();
    br["f_bus"] = column<std::int64_t>(n, [&](std::size_t l) { return c.branches[l].f_bus; });
    br["t_bus"] = column<std::int64_t>(n, [&](std::size_t l) { return c.branches[l].t_bus; });
    br["pf_mw"] = column<double>(n, [&](std::size_t l) { return pf[l]; });
    return br;
}

py::dict gen_table(const grid::Case& c, const std::vector<double>& pg) {
    py::dict gen;
    const std::size_t n = c.generators.size();
    gen["bus"] = column<std::int64_t>(n, [&](std::size_t g) { return c.generators[g].bus; });
    gen["pg_mw"] = column<double>(n, [&](std::size_t g) { return pg[g]; });
    return gen;
}

// `packetgrid pf`: the DC power flow, or AC Newton-Raphson (a case that does not converge
// raises SolverError, as the CLI exits 1).
py::dict pf(const fs::path& path, bool ac) {
    grid::Case c;
    std::vector<double> vm, va, pf, pg;
    std::optional<grid::AcPowerFlowResult> solved;
    {
        py::gil_scoped_release no_gil;
        c = grid::read_case_file(path);
        vm.assign(c.buses.size(), 1.0);
        if (ac) {
            const auto r = grid::solve_ac_power_flow(c);
            if (!r.converged)
                throw core::SolverError(fmt::format(
                    "{}: AC power flow did not converge ({} iterations, mismatch {:.3g} pu)",
                    path.string(), r.iterations, r.max_mismatch_pu));
            vm = r.vm_pu, va = r.va_deg, pf = r.pf_mw, pg = r.pg_mw;
            solved = r;
        } else {
            const auto r = grid::solve_dc_power_flow(c);
            va = r.va_deg, pf = r.pf_mw, pg = r.pg_mw;
        }
    }
    py::dict out;  // Python objects only once the GIL is back
    out["case"] = c.name;
    if (solved) {
        out["iterations"] = solved->iterations;
        out["max_mismatch_pu"] = solved->max_mismatch_pu;
    }
    out["bus"] = bus_table(c, vm, va);
    out["branch"] = branch_table(c, pf);
    out["gen"] = gen_table(c, pg);
    return out;
}

// `packetgrid opf`: the DC OPF on the case's gencost (a problem not solved raises
// SolverError).
py::dict opf(const fs::path& path) {
    grid::Case c;
    control::DcOpfResult r;
    {
        py::gil_scoped_release no_gil;
        c = grid::read_case_file(path);
        r = control::solve_dc_opf(c);
        if (r.status != control::QpStatus::kSolved)
            throw core::SolverError(fmt::format("{}: DC OPF not solved: {} after {} iterations",
                                                path.string(), control::to_string(r.status),
                                                r.iterations));
    }
    py::dict out;
    out["case"] = c.name;
    out["objective"] = r.objective;
    out["iterations"] = r.iterations;
    out["gen"] = gen_table(c, r.pg_mw);
    return out;
}

}  // namespace

void register_power_flow(py::module_& m) {
    m.def("pf", &pf, py::arg("case"), py::arg("ac") = false,
          "Power flow of a MATPOWER (.m) or PSS/E (.raw) case: DC, or AC Newton-Raphson with "
          "ac=True. Returns {'case', 'bus': {bus, vm_pu, va_deg}, 'branch': {f_bus, t_bus, "
          "pf_mw}, 'gen': {bus, pg_mw}} (and 'iterations', 'max_mismatch_pu' for AC), each "
          "table a dict of NumPy arrays in the case's order.");
    m.def("opf", &opf, py::arg("case"),
          "DC optimal power flow on the case's gencost. Returns {'case', 'objective' ($/h), "
          "'iterations', 'gen': {bus, pg_mw}}.");
}

}  // namespace packetgrid::python
