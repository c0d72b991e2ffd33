// SPDX-License-Identifier: MIT
#pragma once

#include <filesystem>
#include <vector>

#include "packetgrid/grid/dynamics.hpp"
#include "packetgrid/sim/csv_writer.hpp"
#include "packetgrid/sim/detail/vpp_port.hpp"
#include "packetgrid/sim/grid_metrics.hpp"
#include "packetgrid/sim/scenario.hpp"

namespace packetgrid::sim::detail {

/// The rows of timeseries.csv (docs/design.md, "Outputs"): t_s, the grid's columns when
/// there is a grid, then each VPP's. A row at t_s reports the step or period ending there.
class TimeseriesRecorder {
  public:
    /// Each VPP whose class_metrics() exist (burnt in) also gets one power column per kind
    /// of device it holds.
    TimeseriesRecorder(const std::filesystem::path& file,
                       const Scenario& sc,
                       const grid::GridModel* g,
                       const std::vector<VppPort>& vpps);
    void record(double t_s,
                const grid::GridModel* g,
                const GridMetrics& metrics,
                const std::vector<VppPort>& vpps);
    void close() { csv_.close(); }

  private:
    CsvWriter csv_;
    std::vector<double> row_;
};

}  // namespace packetgrid::sim::detail
