// SPDX-License-Identifier: MIT
#pragma once

// DC optimal power flow in MATPOWER's conventions (rundcopf): minimize the generators' cost
// (polynomial up to quadratic, or convex piecewise linear through an epigraph variable) under
// the DC power balance, generator limits and RATE_A line limits; PTDF-condensed and solved by
// our interior-point method. It gives the MPC's schedule P_G^r (docs/mpc.md, "What it solves").

#include <vector>

#include "packetgrid/control/qp.hpp"
#include "packetgrid/grid/case.hpp"

namespace packetgrid::control {

struct DcOpfResult {
    QpStatus status = QpStatus::kNumericalError;
    std::vector<double> pg_mw;  ///< per generator (0 when out of service)
    double objective = 0.0;     ///< $/h
    int iterations = 0;
};

/// Throws core::ConfigError for a case without gencost or with a cost it cannot take
/// (a polynomial above degree 2, a non-convex piecewise-linear cost), naming file and line.
DcOpfResult solve_dc_opf(const grid::Case& c, const QpSettings& settings = {});

}  // namespace packetgrid::control
