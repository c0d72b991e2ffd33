// SPDX-License-Identifier: MIT
#pragma once

#include <filesystem>
#include <string>

#include "packetgrid/grid/case.hpp"

namespace packetgrid::grid {

/// Reads a MATPOWER case file, version 2 (`mpc.bus = [...]`) or version 1 (a function
/// returning `baseMVA, bus, gen, branch, areas, gencost`). Understands `%` comments, `...`
/// continuations, `,`/`;`/newline separators, `Inf`/`NaN`, and the cell arrays
/// `mpc.bus_name`, `mpc.gen_name` and `mpc.genfuel`; other fields (dcline, areas, ...) are
/// read and ignored. A syntax error or an inconsistent case throws core::ConfigError naming
/// file, line and row; an unreadable file throws core::IoError.
Case read_matpower(const std::filesystem::path& file);
/// The same from text; `name` stands in for the file name in messages.
Case parse_matpower(const std::string& text, const std::filesystem::path& name);

/// Writes a case as a MATPOWER version 2 file that read_matpower reads back exactly (values
/// printed with round-trip precision). `header` is written as `%` comment lines on top.
std::string to_matpower(const Case& c, const std::string& function_name, const std::string& header);

}  // namespace packetgrid::grid
