// SPDX-License-Identifier: MIT
#include "packetgrid/sim/csv_reader.hpp"

#include <fmt/format.h>

#include <fstream>
#include <sstream>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::sim {

std::map<std::string, std::vector<double>> read_csv_columns(const std::filesystem::path& file) {
    std::ifstream in(file);
    std::string line;
    if (!in || !std::getline(in, line))
        throw core::IoError(fmt::format("{}: cannot read a CSV header", file.string()));
    std::vector<std::string> names;
    std::stringstream hs(line);
    for (std::string c; std::getline(hs, c, ',');) names.push_back(c);
    std::map<std::string, std::vector<double>> columns;
    for (const auto& n : names) columns[n];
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
            if (i >= names.size() || used != c.size())
                throw core::IoError(fmt::format("{}:{}: cell {} '{}' is not a number of a column",
                                                file.string(), number, i + 1, c));
            columns[names[i]].push_back(v);
        }
        if (i != names.size())
            throw core::IoError(fmt::format("{}:{}: {} cells, the header has {}", file.string(),
                                            number, i, names.size()));
    }
    return columns;
}

}  // namespace packetgrid::sim
