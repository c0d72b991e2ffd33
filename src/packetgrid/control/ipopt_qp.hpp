// SPDX-License-Identifier: MIT
#pragma once

// Ipopt (Debian coinor-libipopt-dev, 3.11, MUMPS) as the reference QP backend. Set up fairly
// for a convex QP: the Hessian and both Jacobians are declared constant, and Ipopt runs in its
// Mehrotra predictor-corrector mode (`mehrotra_algorithm yes`, which it documents for convex
// QPs and LPs). Options used, and why, are in docs/mpc.md.

#include "packetgrid/control/qp.hpp"

namespace packetgrid::control {

class IpoptQpSolver final : public QpSolver {
  public:
    /// `mehrotra` false runs Ipopt's default (monotone barrier) algorithm: slower, and more
    /// robust on the degenerate B-theta form with its free angles.
    explicit IpoptQpSolver(QpSettings settings = {}, bool mehrotra = true);
    QpResult solve(const QpProblem& problem) override;
    const char* name() const override { return "ipopt"; }

  private:
    QpSettings settings_;
    bool mehrotra_;
};

}  // namespace packetgrid::control
