// SPDX-License-Identifier: MIT
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace packetgrid::phasor {

/// One dynamic-model record of a PSS/E DYR file: `BUS 'MODEL' ID p1 p2 ... /`, the record
/// free-form over as many lines as it takes, ended by '/'.
struct DyrRecord {
    int bus = 0;
    std::string model;  ///< upper case, blanks removed ("GENROU")
    std::string id;     ///< machine id, quotes and blanks removed ("1")
    std::vector<double> params;
    int line = 0;  ///< line of the record's first token
};

/// ANDES's event record `MODEL 'Toggle' NAME T /`: at T seconds the named device changes
/// its status. Lines are named `Line_0`, `Line_1`, ... in case order (branches, then
/// transformers), as ANDES numbers them.
struct DyrToggle {
    std::string model;   ///< "Line"
    std::string device;  ///< "Line_8"
    double t_s = 0.0;
    int line = 0;
};

struct DyrFile {
    std::filesystem::path source;
    std::vector<DyrRecord> records;
    std::vector<DyrToggle> toggles;
};

/// Reads a DYR file. Errors (an unterminated record, a bus that is not an integer, a
/// parameter that is not a number) throw core::ConfigError naming file, line and record;
/// an unreadable file throws core::IoError. Which models are supported is decided later,
/// against the case (dynamic_models.hpp).
DyrFile read_dyr(const std::filesystem::path& file);
DyrFile parse_dyr(const std::string& text, const std::filesystem::path& name);

}  // namespace packetgrid::phasor
