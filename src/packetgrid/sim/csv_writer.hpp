// SPDX-License-Identifier: MIT
#pragma once

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

namespace packetgrid::sim {

/// One column of timeseries.csv: its name (with the unit in it) and how many decimals it is
/// written with (-1 for an integer count). Fixed decimals keep files byte-comparable and
/// readable; 6 decimals of MW is 1 W.
struct CsvColumn {
    std::string name;
    int decimals = 6;
};

/// Streams rows of numbers to a CSV file: one header row, no trailer.
class CsvWriter {
  public:
    CsvWriter(const std::filesystem::path& path, std::vector<CsvColumn> columns);
    ~CsvWriter();
    CsvWriter(const CsvWriter&) = delete;
    CsvWriter& operator=(const CsvWriter&) = delete;

    /// `values` has one entry per column. Throws core::SolverError naming the column and
    /// the row's first value (t_s) if one is NaN or infinite.
    void write_row(const std::vector<double>& values);
    /// Flushes and closes; throws core::IoError if anything failed to write.
    void close();

  private:
    void check_row(const std::vector<double>& values) const;
    std::filesystem::path path_;
    std::int64_t rows_ = 0;
    std::vector<CsvColumn> columns_;
    std::FILE* file_ = nullptr;
    std::string line_;
};

}  // namespace packetgrid::sim
