// SPDX-License-Identifier: MIT
#include "packetgrid/sim/csv_reader.hpp"

#include <fmt/format.h>

#include <fstream>
#include <sstream>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::sim {

namespace {

bool is_integer_text(const std::string& c) {
    const std::size_t digits = c.starts_with('-') ? 1 : 0;
    return c.size() > digits && c.find_first_not_of("0123456789", digits) == std::string::npos;
}

}  // namespace

std::vector<CsvColumnValues> parse_csv_columns(const std::string& text, const std::string& name) {
    std::istringstream in(text);
    std::string line;
    if (!std::getline(in, line))
        throw core::IoError(fmt::format("{}: cannot read a CSV header", name));
    std::vector<CsvColumnValues> columns;
    std::stringstream hs(line);
    for (std::string c; std::getline(hs, c, ',');) columns.emplace_back().name = c;
    for (int number = 2; std::getline(in, line); ++number) {
        std::stringstream ss(line);
        std::size_t i = 0;
        for (std::string c; std::getline(ss, c, ','); ++i) {
            std::size_t used = 0;
            double v = 0.0;
            try {
                v = std::stod(c, &used);
            } catch (const std::exception&) {
                used = 0;
            }
            if (i >= columns.size() || used != c.size())
                throw core::IoError(fmt::format("{}:{}: cell {} '{}' is not a number of a column",
                                                name, number, i + 1, c));
            if (number == 2) columns[i].integer = is_integer_text(c);
            columns[i].values.push_back(v);
        }
        if (i != columns.size())
            throw core::IoError(
                fmt::format("{}:{}: {} cells, the header has {}", name, number, i, columns.size()));
    }
    return columns;
}

std::map<std::string, std::vector<double>> read_csv_columns(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) throw core::IoError(fmt::format("{}: cannot read a CSV header", file.string()));
    std::ostringstream text;
    text << in.rdbuf();
    std::map<std::string, std::vector<double>> columns;
    for (auto& c : parse_csv_columns(text.str(), file.string()))
        columns[c.name] = std::move(c.values);
    return columns;
}

}  // namespace packetgrid::sim
