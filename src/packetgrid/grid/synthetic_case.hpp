// SPDX-License-Identifier: MIT
#pragma once

#include <cstdint>
#include <string>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/grid/case.hpp"

namespace packetgrid::grid {

/// The paper's system in size and shape (docs/grid.md, "The synthetic 161-bus system"): the real
/// VELCO data is not public, so we generate our own. docs/grid.md explains every choice.
struct SyntheticCaseOptions {
    std::uint64_t seed = 161;
    int internal_buses = 150;  ///< area 1; the external equivalent's network has the rest
    int buses = 161;
    int branches = 223;
    int tie_lines = 3;
    double load_mw = 609.0;
    double renewable_fraction = 0.5;
    int renewable_units = 20;

    bool is_valid(core::Refusal* why = nullptr) const;
};

struct SyntheticCase {
    Case grid;
    int battery_bus = 0;           ///< where the grid battery connects (no binding line)
    std::vector<int> fleet_buses;  ///< load buses that host the PEM fleet
    std::string description;       ///< header of the written file: how it was made
};

/// Generates the case deterministically from the seed: a geometric graph (minimum spanning
/// tree plus the shortest extra lines) per area, three tie lines, log-normal loads, wind
/// and solar units, machines ext (REF), g1 (droop only) and g2 (AGC), and line ratings from
/// the base flows and the battery's transfer sensitivities. Throws core::SolverError if the
/// result fails its own checks (an AC power flow that does not converge, a binding line on
/// the battery's transfer).
SyntheticCase make_synthetic_case(const SyntheticCaseOptions& options);

}  // namespace packetgrid::grid
