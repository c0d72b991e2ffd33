// SPDX-License-Identifier: MIT
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>

#include "packetgrid/sim/output_dir.hpp"
#include "packetgrid/sim/scenario.hpp"

namespace packetgrid::report {

/// The figures of a scenario's run, staged in `out` beside its files: the paper's four
/// panels when the run has a grid, a battery and a PEM fleet; each VPP's tracking figure;
/// a mixed fleet's power by kind of device. `summary` is the run's summary.json and
/// `timeseries_csv` its timeseries.csv. A figure that cannot be drawn (no gnuplot, a
/// gnuplot failure) is a warning on stderr, never an error: the run's numbers stand without
/// it. `packetgrid run` and the Python front's Result.write both draw them here.
void write_run_figures(const sim::Scenario& scenario,
                       const nlohmann::ordered_json& summary,
                       const std::filesystem::path& timeseries_csv,
                       sim::OutputDir& out);

}  // namespace packetgrid::report
