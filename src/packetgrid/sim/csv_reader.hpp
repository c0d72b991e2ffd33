// SPDX-License-Identifier: MIT
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace packetgrid::sim {

/// One column of a numeric CSV, in the file's order.
struct CsvColumnValues {
    std::string name;
    std::vector<double> values;
    /// Written as integers (its first cell all digits, as CsvWriter writes a count column).
    bool integer = false;
};

/// A numeric CSV with one header row (as CsvWriter writes timeseries.csv), from its text;
/// `name` stands for the file in messages. Each value is the nearest double to its cell.
/// Throws core::IoError naming the file and line when a row has the wrong number of cells or
/// a cell is not a number.
std::vector<CsvColumnValues> parse_csv_columns(const std::string& text, const std::string& name);

/// The same from a file, as columns by name. Throws core::IoError also when it cannot be read.
std::map<std::string, std::vector<double>> read_csv_columns(const std::filesystem::path& file);

}  // namespace packetgrid::sim
