// SPDX-License-Identifier: MIT
#pragma once

// Our primal-dual interior-point method for convex QPs (Mehrotra predictor-corrector;
// Nocedal & Wright, Numerical Optimization, 2nd ed., section 16.6; docs/mpc.md, "The QP layer").
//
// Every bound becomes a one-sided constraint c_k' x - d_k = s_k >= 0 with multiplier
// z_k >= 0. The Newton system is condensed to the quasi-definite KKT matrix
//
//   [ P + C' (Z/S) C + rho I    A_eq'    ]
//   [ A_eq                      -delta I ]
//
// (rho = delta = 1e-9, removed again by two steps of iterative refinement) and factored by a
// sparse LDL'. The matrix's pattern does not depend on the iterate, so its symbolic
// analysis is done once and kept as long as the problems keep their structure: in the MPC
// only bounds, the linear term and the set of lazy line rows change, and every line row of
// a stage touches the same variables, so the pattern stays put from one solve to the next.
// With stage hints the unknowns are ordered stage by stage (equality rows next to their
// stage's variables), which makes the KKT matrix banded and its factor fill-free beyond the
// band; without hints the ordering is AMD.

#include <memory>

#include "packetgrid/control/qp.hpp"

namespace packetgrid::control {

class InteriorPointSolver final : public QpSolver {
  public:
    explicit InteriorPointSolver(QpSettings settings = {});
    ~InteriorPointSolver() override;
    InteriorPointSolver(const InteriorPointSolver&) = delete;
    InteriorPointSolver& operator=(const InteriorPointSolver&) = delete;

    QpResult solve(const QpProblem& problem) override;
    const char* name() const override { return "ipm"; }

    /// Symbolic analyses of the KKT pattern done so far (one per distinct pattern).
    int symbolic_analyses() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace packetgrid::control
