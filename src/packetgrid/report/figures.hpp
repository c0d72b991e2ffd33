// SPDX-License-Identifier: MIT
#pragma once

#include <filesystem>
#include <string>

namespace packetgrid::report {

/// Draws one VPP's tracking figure from a timeseries.csv: regulation power against its
/// reference (top) and state of charge (bottom), against time in minutes. Uses gnuplot's
/// PNG terminal; returns false with `error` set if gnuplot is missing or fails.
bool write_vpp_tracking_figure(const std::filesystem::path& csv,
                               const std::string& vpp,
                               const std::filesystem::path& png,
                               const std::string& title,
                               std::string* error);

/// True when a gnuplot binary is on PATH.
bool gnuplot_available();

}  // namespace packetgrid::report
