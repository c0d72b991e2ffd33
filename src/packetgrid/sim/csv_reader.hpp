// SPDX-License-Identifier: MIT
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace packetgrid::sim {

/// A numeric CSV with one header row (as CsvWriter writes timeseries.csv), as columns by
/// name. Throws core::IoError naming the file (and line) when it cannot be read, a row has
/// the wrong number of cells or a cell is not a number.
std::map<std::string, std::vector<double>> read_csv_columns(const std::filesystem::path& file);

}  // namespace packetgrid::sim
