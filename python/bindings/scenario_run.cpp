// SPDX-License-Identifier: MIT
#include "scenario_run.hpp"

#include <pybind11/numpy.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>
#include <stdlib.h>

#include <atomic>
#include <fstream>
#include <optional>
#include <sstream>

#include "interruptible.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/report/run_figures.hpp"
#include "packetgrid/sim/csv_reader.hpp"
#include "packetgrid/sim/engine.hpp"

namespace py = pybind11;
namespace fs = std::filesystem;

namespace packetgrid::python {

namespace {

// The files of a run, as `packetgrid run` writes them (figures aside: write_outputs draws
// them on request).
const char* const kRunFiles[] = {"timeseries.csv", "summary.json", "scenario.resolved.toml"};

// A scratch folder of its own under the system's temporary folder, removed with everything in
// it when the run's files have been read.
class ScratchDir {
  public:
    ScratchDir() {
        std::string pattern = (fs::temp_directory_path() / "packetgrid-run-XXXXXX").string();
        if (mkdtemp(pattern.data()) == nullptr)
            throw core::IoError(pattern + ": cannot create a scratch folder for the run");
        path_ = pattern;
    }
    ~ScratchDir() {
        std::error_code ec;
        fs::remove_all(path_, ec);
    }
    ScratchDir(const ScratchDir&) = delete;
    ScratchDir& operator=(const ScratchDir&) = delete;
    const fs::path& path() const { return path_; }

  private:
    fs::path path_;
};

std::string read_file(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    if (!in) throw core::IoError(p.string() + ": cannot read the run's output");
    std::ostringstream os;
    os << in.rdbuf();
    return os.str();
}

// A vector handed to NumPy without a copy: the array owns it through a capsule.
template <class T>
py::array adopt(std::vector<T>&& values) {
    auto* owned = new std::vector<T>(std::move(values));
    py::capsule owner(owned, [](void* p) { delete static_cast<std::vector<T>*>(p); });
    return py::array_t<T>(static_cast<py::ssize_t>(owned->size()), owned->data(), owner);
}

struct RunFiles {
    std::map<std::string, std::string> text;
};

// Stops runs from another thread: sweep() sets it when one of its runs fails or Ctrl-C comes.
class StopToken {
  public:
    void set() { stop_ = true; }
    bool is_set() const { return stop_; }

  private:
    std::atomic<bool> stop_{false};
};

// Runs the engine off the GIL, stopped by Ctrl-C or the token at its next step
// (run_interruptibly), in a scratch folder removed whatever happens.
RunFiles run_interruptible(const sim::Scenario& sc,
                           unsigned threads,
                           bool progress,
                           const StopToken* token) {
    ScratchDir scratch;
    run_interruptibly(
        [&](const std::atomic<bool>& stop) {
            sim::OutputDir out(scratch.path());
            sim::RunOptions options;
            options.threads = threads;
            options.progress = progress;
            options.stop = &stop;
            sim::run_scenario(sc, out, options);
            out.commit();
        },
        [token] { return token != nullptr && token->is_set(); });
    RunFiles files;
    for (const char* name : kRunFiles) files.text[name] = read_file(scratch.path() / name);
    return files;
}

py::dict run(const sim::Scenario& sc, unsigned threads, bool progress, const StopToken* token) {
    RunFiles files = run_interruptible(sc, threads, progress, token);
    std::vector<sim::CsvColumnValues> cols;
    {
        py::gil_scoped_release no_gil;
        cols = sim::parse_csv_columns(files.text.at("timeseries.csv"), "timeseries.csv");
    }
    py::list names, arrays;
    for (auto& c : cols) {
        names.append(c.name);
        if (c.integer)  // a count column as int64 (its doubles are whole numbers below 2^53)
            arrays.append(adopt(std::vector<std::int64_t>(c.values.begin(), c.values.end())));
        else
            arrays.append(adopt(std::move(c.values)));
    }
    py::dict file_bytes;
    for (const auto& [name, text] : files.text) file_bytes[py::str(name)] = py::bytes(text);
    py::dict out;
    out["columns"] = names;
    out["arrays"] = arrays;
    out["files"] = file_bytes;
    return out;
}

// The run's files into `dir`, all or nothing (sim::OutputDir), and its figures if asked.
void write_outputs(const sim::Scenario& sc,
                   const std::map<std::string, std::string>& files,
                   const fs::path& dir,
                   bool figures) {
    py::gil_scoped_release no_gil;
    sim::OutputDir out(dir);
    for (const auto& [name, text] : files) out.write_text(name, text);
    if (figures) {
        const nlohmann::ordered_json summary =
            nlohmann::ordered_json::parse(files.at("summary.json"));
        const fs::path csv = out.stage("timeseries.csv");
        report::write_run_figures(sc, summary, csv, out);
    }
    out.commit();
}

}  // namespace

void register_scenario_run(py::module_& m) {
    py::class_<StopToken>(m, "StopToken",
                          "Stops the runs given it (run(..., stop=token)) at their next step.")
        .def(py::init<>())
        .def("set", &StopToken::set)
        .def("is_set", &StopToken::is_set);
    py::class_<sim::Scenario, std::shared_ptr<sim::Scenario>>(
        m, "LoadedScenario", "A scenario as the CLI loads it (wrapped by packetgrid.Scenario).")
        .def_property_readonly("name", [](const sim::Scenario& s) { return s.name; })
        .def_property_readonly("source", [](const sim::Scenario& s) { return s.source; })
        .def_property_readonly("overrides", [](const sim::Scenario& s) { return s.overrides; })
        .def_property_readonly("resolved_toml", &sim::resolved_toml,
                               "Every value the run uses, as TOML.");
    m.def(
        "load_scenario",
        [](const fs::path& path, const std::vector<std::string>& overrides) {
            return std::make_shared<sim::Scenario>(sim::load_scenario(path, overrides));
        },
        py::arg("path"), py::arg("overrides"),
        "Loads a scenario file with 'key=value' overrides as `--set` applies them.");
    m.def(
        "parse_scenario",
        [](const std::string& text, const std::string& name) {
            return std::make_shared<sim::Scenario>(sim::parse_scenario(text, name));
        },
        py::arg("text"), py::arg("name"),
        "Reads a scenario from TOML text; `name` stands for the file in messages.");
    m.def("run", &run, py::arg("scenario"), py::arg("threads"), py::arg("progress"),
          py::arg("stop").none(true),
          "Runs a scenario; returns its columns, their arrays and its files.");
    m.def("write_outputs", &write_outputs, py::arg("scenario"), py::arg("files"), py::arg("dir"),
          py::arg("figures"), "Writes a run's files (and figures) into a folder, all or nothing.");
}

}  // namespace packetgrid::python
