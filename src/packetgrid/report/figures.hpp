// SPDX-License-Identifier: MIT
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace packetgrid::report {

/// Draws one VPP's tracking figure from a timeseries.csv: regulation power against its
/// reference (top) and state of charge (bottom), against time in minutes. Uses gnuplot's
/// PNG terminal; returns false with `error` set if gnuplot is missing or fails.
bool write_vpp_tracking_figure(const std::filesystem::path& csv,
                               const std::string& vpp,
                               const std::filesystem::path& png,
                               const std::string& title,
                               std::string* error);

/// Draws a mixed fleet's power by kind of device (the timeseries' vpp_<name>_<class>_p_mw
/// columns, one line each, `classes` naming them) against time in minutes.
bool write_class_power_figure(const std::filesystem::path& csv,
                              const std::string& vpp,
                              const std::vector<std::string>& classes,
                              const std::filesystem::path& png,
                              const std::string& title,
                              std::string* error);

/// The paper's four panels (Figs. 4 and 5): (a) PEM VPP power and reference, (b) battery
/// power, reference and SoC, (c) generator outputs, (d) generators' mean frequency.
struct PaperPanels {
    std::string title;
    std::string pem = "pem";
    std::string battery = "battery";
    std::vector<std::string> machines;
    std::vector<double> initial_mw;  ///< each machine's output at t = 0 (panel c plots deviations)
};
bool write_paper_panels_figure(const std::filesystem::path& csv,
                               const PaperPanels& panels,
                               const std::filesystem::path& png,
                               std::string* error);

/// Two or more runs of the paper's system overlaid panel by panel (the demo's side-by-side
/// comparison): battery power and SoC, PEM VPP power and SoC, one machine's output, the
/// generators' mean frequency. Every run's timeseries.csv must have the same columns.
struct ComparedRun {
    std::string label;  ///< legend text, e.g. "AGC"
    std::filesystem::path csv;
};
struct ComparisonPanels {
    std::string title;
    std::string pem = "pem";
    std::string battery = "battery";
    std::string machine = "g2";  ///< the dispatched machine to plot
};
bool write_comparison_figure(const std::vector<ComparedRun>& runs,
                             const ComparisonPanels& panels,
                             const std::filesystem::path& png,
                             std::string* error);

/// A transient-stability run's three panels from its timeseries.csv: machine angles
/// relative to the first machine (deg), machine speeds (pu), bus voltage magnitudes (pu),
/// against time in seconds. `machines` are the gen_<bus>_<id> stems, `buses` the bus numbers
/// to draw (all of them up to a dozen; the caller picks).
bool write_tds_figure(const std::filesystem::path& csv,
                      const std::vector<std::string>& machines,
                      const std::vector<int>& buses,
                      const std::filesystem::path& png,
                      const std::string& title,
                      std::string* error);

/// True when a gnuplot binary is on PATH.
bool gnuplot_available();

}  // namespace packetgrid::report
