// SPDX-License-Identifier: MIT
#pragma once

// timeseries.csv as columns by name (tests of whole runs).

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace packetgrid::testing {

inline std::map<std::string, std::vector<double>> read_columns(const std::filesystem::path& p) {
    std::ifstream in(p);
    std::string line;
    std::getline(in, line);
    std::vector<std::string> names;
    std::stringstream hs(line);
    for (std::string c; std::getline(hs, c, ',');) names.push_back(c);
    std::map<std::string, std::vector<double>> s;
    while (std::getline(in, line)) {
        std::stringstream ss(line);
        std::size_t i = 0;
        for (std::string c; std::getline(ss, c, ','); ++i) s[names[i]].push_back(std::stod(c));
    }
    return s;
}

}  // namespace packetgrid::testing
