// SPDX-License-Identifier: MIT
#include "fleet.hpp"

#include <pybind11/stl.h>

#include <deque>
#include <optional>
#include <string>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/thread_pool.hpp"
#include "packetgrid/pem/fleet_vpp.hpp"
#include "packetgrid/sim/engine.hpp"
#include "packetgrid/sim/reference_signal.hpp"
#include "packetgrid/sim/scenario.hpp"

namespace py = pybind11;

namespace packetgrid::python {

namespace {

// One of a scenario's fleet VPPs, stepped by its caller: the same FleetVpp, seed and
// reference signal the engine builds for it (sim::vpp_seed), so that fed the engine's
// references it reports what the engine's run records.
class SteppableFleet {
  public:
    SteppableFleet(const sim::Scenario& sc, std::size_t index, unsigned threads)
        : seed_(sim::vpp_seed(sc.seed, index)),
          pool_(threads),
          vpp_(sc.vpps.at(index).vpp, seed_, &pool_),
          signal_(sc.vpps.at(index).reference, seed_) {}

    void burn_in() {
        if (burnt_in_) throw core::ConfigError("Fleet.burn_in: the fleet is already burnt in");
        py::gil_scoped_release no_gil;
        vpp_.burn_in();
        burnt_in_ = true;
    }
    pem::VirtualBatteryReport step(double p_ref_mw) {
        if (!std::isfinite(p_ref_mw))
            throw core::ConfigError(
                core::Refusal::of("p_ref_mw", std::to_string(p_ref_mw), "a finite number of MW"));
        if (!burnt_in_) burn_in();
        py::gil_scoped_release no_gil;
        const pem::VirtualBatteryReport r = vpp_.step(p_ref_mw);
        ++steps_;
        return r;
    }
    double reference_mw(double t_s) const { return signal_.at(t_s); }
    double t_s() const { return static_cast<double>(steps_) * vpp_.period_s(); }
    const pem::FleetVpp& vpp() const { return vpp_; }
    std::uint64_t seed() const { return seed_; }
    bool burnt_in() const { return burnt_in_; }

  private:
    std::uint64_t seed_;
    core::ThreadPool pool_;
    pem::FleetVpp vpp_;
    sim::ReferenceSignal signal_;
    bool burnt_in_ = false;
    std::int64_t steps_ = 0;
};

void register_report(py::module_& m) {
    using R = pem::VirtualBatteryReport;
    auto cls = py::class_<R>(m, "Report",
                             "What a VPP reports for one period: the virtual battery of the "
                             "paper's Eq. (1). MW consumption-positive; p_mw is regulation power "
                             "P - P_base.");
    // Docstrings outlive the call (pybind11 keeps the pointer it is given): a deque's
    // elements stay where they are as it grows.
    static std::deque<std::string> docs;
    R::fields([&](const char* key, auto member, const pem::ReportFieldInfo& info) {
        const std::string unit = info.unit;
        docs.push_back(std::string(info.doc) + (unit.empty() ? "" : ", " + unit));
        cls.def_readonly(key, member, docs.back().c_str());
    });
    cls.def("__repr__", [](const R& r) {
        return "Report(p_mw=" + std::to_string(r.p_mw) +
               ", p_ref_mw=" + std::to_string(r.p_ref_mw) + ", soc=" + std::to_string(r.soc) + ")";
    });
}

}  // namespace

void register_fleet(py::module_& m) {
    register_report(m);
    py::class_<SteppableFleet>(m, "FleetCore",
                               "A scenario's fleet VPP (wrapped by packetgrid.Fleet).")
        .def(py::init<const sim::Scenario&, std::size_t, unsigned>(), py::arg("scenario"),
             py::arg("index"), py::arg("threads"))
        .def("burn_in", &SteppableFleet::burn_in)
        .def("step", &SteppableFleet::step, py::arg("p_ref_mw"))
        .def("reference_mw", &SteppableFleet::reference_mw, py::arg("t_s"))
        .def_property_readonly("t_s", &SteppableFleet::t_s)
        .def_property_readonly("seed", &SteppableFleet::seed)
        .def_property_readonly("burnt_in", &SteppableFleet::burnt_in)
        .def_property_readonly("report", [](const SteppableFleet& f) { return f.vpp().report(); })
        .def_property_readonly("period_s",
                               [](const SteppableFleet& f) { return f.vpp().period_s(); })
        .def_property_readonly("devices",
                               [](const SteppableFleet& f) { return f.vpp().devices(); });
}

}  // namespace packetgrid::python
