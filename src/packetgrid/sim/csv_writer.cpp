// SPDX-License-Identifier: MIT
#include "packetgrid/sim/csv_writer.hpp"

#include <fmt/format.h>

#include <cmath>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::sim {

CsvWriter::CsvWriter(const std::filesystem::path& path, std::vector<CsvColumn> columns)
    : path_(path), columns_(std::move(columns)) {
    file_ = std::fopen(path.c_str(), "wb");
    if (file_ == nullptr) throw core::IoError(path.string() + ": cannot open for writing");
    std::string header;
    for (std::size_t i = 0; i < columns_.size(); ++i) {
        if (i) header += ',';
        header += columns_[i].name;
    }
    header += '\n';
    std::fputs(header.c_str(), file_);
}

CsvWriter::~CsvWriter() {
    if (file_ != nullptr) std::fclose(file_);
}

// A value that is not finite (or an integer column beyond 64 bits) means the run diverged:
// refuse it, naming where, rather than commit an output holding "nan".
void CsvWriter::check_row(const std::vector<double>& values) const {
    for (std::size_t i = 0; i < columns_.size(); ++i) {
        const double v = values[i];
        if (std::isfinite(v) && (columns_[i].decimals >= 0 || std::abs(v) < 9.2e18)) continue;
        // The file as the user knows it: OutputDir stages "name" as ".name.tmp".
        std::string name = path_.filename().string();
        if (name.size() > 5 && name.front() == '.' && name.ends_with(".tmp"))
            name = name.substr(1, name.size() - 5);
        throw core::SolverError(fmt::format(
            "{}: {} = {} in data row {} ({} = {}): the values diverged; nothing was written", name,
            columns_[i].name, v, rows_ + 1, columns_[0].name, values[0]));
    }
}

void CsvWriter::write_row(const std::vector<double>& values) {
    check_row(values);
    ++rows_;
    line_.clear();
    for (std::size_t i = 0; i < columns_.size(); ++i) {
        if (i) line_ += ',';
        const double v = values[i];
        if (columns_[i].decimals < 0) {
            fmt::format_to(std::back_inserter(line_), "{}",
                           static_cast<long long>(std::llround(v)));
        } else {
            // Normalize -0.000000 to 0.000000 so equal values print equally.
            const double scale = std::pow(10.0, columns_[i].decimals);
            const double r = std::round(v * scale) / scale;
            fmt::format_to(std::back_inserter(line_), "{:.{}f}", r == 0.0 ? 0.0 : r,
                           columns_[i].decimals);
        }
    }
    line_ += '\n';
    std::fwrite(line_.data(), 1, line_.size(), file_);
}

void CsvWriter::close() {
    if (file_ == nullptr) return;
    const bool ok = std::ferror(file_) == 0;
    const bool closed = std::fclose(file_) == 0;
    file_ = nullptr;
    if (!ok || !closed) throw core::IoError(path_.string() + ": write failed");
}

}  // namespace packetgrid::sim
