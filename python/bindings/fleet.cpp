// SPDX-License-Identifier: MIT
#include "fleet.hpp"

#include <fmt/format.h>
#include <pybind11/stl.h>

#include <cmath>
#include <deque>
#include <mutex>
#include <optional>
#include <string>

#include "interruptible.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/thread_pool.hpp"
#include "packetgrid/pem/fleet_vpp.hpp"
#include "packetgrid/sim/engine.hpp"
#include "packetgrid/sim/reference_signal.hpp"
#include "packetgrid/sim/scenario.hpp"

namespace py = pybind11;

namespace packetgrid::python {

namespace {

// The largest reference a fleet takes, MW either way: the bound the VPP server's operator
// API holds a reference to (net's parse_reference_body).
constexpr double kMaxReferenceMw = 1e5;

// One of a scenario's fleet VPPs, stepped by its caller: the same FleetVpp, seed and
// reference signal the engine builds for it (sim::vpp_seed), so that fed the engine's
// references it reports what the engine's run records.
//
// One object may be used from several Python threads: every use holds its mutex, so steps
// and the burn-in run one at a time, each in some serial order (two threads stepping it at
// once corrupted it, the hostile probe's finding 18). The mutex is only ever taken with the
// GIL released (lock()), so a thread waiting for it never holds up the one inside, which
// takes the GIL back only to look for signals during the burn-in.
class SteppableFleet {
  public:
    SteppableFleet(const sim::Scenario& sc, std::size_t index, unsigned threads)
        : seed_(sim::vpp_seed(sc.seed, index)),
          pool_(threads),
          vpp_(sc.vpps.at(index).vpp, seed_, &pool_),
          signal_(sc.vpps.at(index).reference, seed_) {}

    void burn_in() {
        const auto held = lock();
        if (burnt_in_) throw core::ConfigError("Fleet.burn_in: the fleet is already burnt in");
        burn_in_held();
    }
    pem::VirtualBatteryReport step(double p_ref_mw) {
        if (!(std::abs(p_ref_mw) <= kMaxReferenceMw))  // NaN fails it too
            throw core::ConfigError(core::Refusal::of(
                "p_ref_mw", fmt::format("{}", p_ref_mw),
                fmt::format("a finite number of MW within [-{0:g}, {0:g}]", kMaxReferenceMw)));
        const auto held = lock();
        if (!burnt_in_) burn_in_held();
        py::gil_scoped_release no_gil;
        const pem::VirtualBatteryReport r = vpp_.step(p_ref_mw);
        ++steps_;
        return r;
    }
    double reference_mw(double t_s) const { return signal_.at(t_s); }
    double t_s() const {
        const auto held = lock();
        return static_cast<double>(steps_) * vpp_.period_s();
    }
    pem::VirtualBatteryReport report() const {
        const auto held = lock();
        return vpp_.report();
    }
    double period_s() const { return vpp_.period_s(); }
    std::int64_t devices() const { return vpp_.devices(); }
    std::uint64_t seed() const { return seed_; }
    bool burnt_in() const {
        const auto held = lock();
        return burnt_in_;
    }

  private:
    std::unique_lock<std::mutex> lock() const {
        py::gil_scoped_release no_gil;
        return std::unique_lock(mutex_);
    }
    // The burn-in off the GIL, stopped by Ctrl-C within an hour of simulated time as a run's
    // is (it took 21 s unstoppable for a large fleet); one interrupted resumes where it
    // stopped at the next call.
    void burn_in_held() {
        run_interruptibly([this](const std::atomic<bool>& stop) { vpp_.burn_in(&stop); });
        burnt_in_ = true;
    }

    mutable std::mutex mutex_;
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
        .def_property_readonly("report", &SteppableFleet::report)
        .def_property_readonly("period_s", &SteppableFleet::period_s)
        .def_property_readonly("devices", &SteppableFleet::devices);
}

}  // namespace packetgrid::python
