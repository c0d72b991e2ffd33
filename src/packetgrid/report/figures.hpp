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

/// True when a gnuplot binary is on PATH.
bool gnuplot_available();

}  // namespace packetgrid::report
