// SPDX-License-Identifier: MIT
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "packetgrid/grid/case.hpp"

namespace packetgrid::grid {

/// A PSS/E RAW file read into the MATPOWER data model, with what the reader could not carry.
struct PsseCase {
    Case c;
    /// BASFRQ of the header (60 when the header leaves it empty).
    double base_frequency_hz = 60.0;
    /// Records read approximately or skipped, one line each, naming file, line and record
    /// (a switched shunt held at its initial value, a load's constant-current part taken as
    /// constant power in the power flow, ...).
    std::vector<std::string> warnings;
};

/// Reads a PSS/E RAW file, version 32 or 33: buses, loads, fixed shunts, generators
/// (machine id and ZSORCE kept), non-transformer branches (circuit id kept, line shunts added
/// to their buses), two-winding transformers (CW, CZ and CM codes 1-3, 1-3 and 1; winding 2's
/// ratio moved to winding 1 with the impedance referred across it, as MATPOWER's psse2mpc
/// does) and areas. Switched shunts are held at BINIT; impedance-correction tables,
/// multi-section groupings, zones, owners and inter-area transfers are skipped (with a
/// warning where the case uses them). Three-winding transformers, DC lines, FACTS devices,
/// GNE devices, induction machines and generator step-up data (RT, XT) are refused. Errors
/// throw core::ConfigError naming file, line, record and field; an unreadable file throws
/// core::IoError.
PsseCase read_psse_raw(const std::filesystem::path& file);
/// The same from text; `name` stands in for the file name in messages.
PsseCase parse_psse_raw(const std::string& text, const std::filesystem::path& name);

/// Reads a case by its extension: `.raw` as PSS/E (its warnings appended to `warnings` and
/// its BASFRQ written to `base_frequency_hz` when they are given), anything else as MATPOWER
/// (60 Hz).
Case read_case_file(const std::filesystem::path& file,
                    std::vector<std::string>* warnings = nullptr,
                    double* base_frequency_hz = nullptr);

}  // namespace packetgrid::grid
