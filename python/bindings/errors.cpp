// SPDX-License-Identifier: MIT
#include "errors.hpp"

#include "packetgrid/core/errors.hpp"

namespace py = pybind11;

namespace packetgrid::python {

namespace {

// Created once and kept for the interpreter's life (a static py::object would be released
// after the interpreter is gone).
PyObject* g_scenario_error = nullptr;
PyObject* g_io_error = nullptr;
PyObject* g_solver_error = nullptr;

PyObject* new_class(py::module_& m, const char* name, PyObject* base, const char* doc) {
    PyObject* type =
        PyErr_NewExceptionWithDoc((std::string("packetgrid.") + name).c_str(), doc, base, nullptr);
    if (type == nullptr) throw py::error_already_set();
    m.add_object(name, py::handle(type));
    return type;
}

// ScenarioError(message) with file, line, column, path, key, value and rule set from the
// refusal (None where the error has none: malformed TOML, a malformed --set).
void raise_scenario_error(const core::ConfigError& e) {
    py::object error = py::reinterpret_borrow<py::object>(g_scenario_error)(e.what());
    py::object none = py::none();
    const auto& r = e.refusal();
    auto text = [&](const std::string& s) -> py::object {
        return r && !s.empty() ? py::object(py::str(s)) : none;
    };
    error.attr("file") = r ? text(r->file) : none;
    error.attr("line") = r && r->line > 0 ? py::object(py::int_(r->line)) : none;
    error.attr("column") = r && r->line > 0 ? py::object(py::int_(r->column)) : none;
    error.attr("path") = r ? text(r->path) : none;
    error.attr("key") = r ? text(r->key) : none;
    error.attr("value") = r ? text(r->value) : none;
    error.attr("rule") = r ? text(r->rule) : none;
    PyErr_SetObject(g_scenario_error, error.ptr());
}

}  // namespace

void register_errors(py::module_& m) {
    g_scenario_error = new_class(
        m, "ScenarioError", PyExc_ValueError,
        "A scenario (or a value given for one of its keys) that the CLI would refuse, with the "
        "CLI's message. Attributes: file, line, column (where the key was written, or the "
        "'--set key=value' that set it), path (its table, e.g. 'vpp[0]'), key, value and rule; "
        "None where unknown.");
    // The facts default to None on the class, so that one raised from Python code (the
    // package's own checks) reads the same as one from C++.
    for (const char* fact : {"file", "line", "column", "path", "key", "value", "rule"})
        if (PyObject_SetAttrString(g_scenario_error, fact, Py_None) != 0)
            throw py::error_already_set();
    g_io_error = new_class(m, "IoError", PyExc_OSError,
                           "A file that cannot be read or written; the message names it.");
    g_solver_error = new_class(m, "SolverError", PyExc_RuntimeError,
                               "A numerical procedure that could not go on (a power flow that "
                               "does not converge, a run whose values diverged).");
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const core::ConfigError& e) {
            raise_scenario_error(e);
        } catch (const core::IoError& e) {
            PyErr_SetString(g_io_error, e.what());
        } catch (const core::SolverError& e) {
            PyErr_SetString(g_solver_error, e.what());
        } catch (const core::Interrupted& e) {
            PyErr_SetString(PyExc_KeyboardInterrupt, e.what());
        }
    });
}

}  // namespace packetgrid::python
