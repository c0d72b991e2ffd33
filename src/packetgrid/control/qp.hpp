// SPDX-License-Identifier: MIT
#pragma once

// Convex quadratic programs behind one interface (docs/mpc.md, "The QP layer"), in OSQP's form plus
// variable bounds:
//
//   minimize    1/2 x' P x + q' x + offset
//   subject to  l <= A x <= u,   x_lower <= x <= x_upper
//
// P is symmetric positive semidefinite and stored as its upper triangle (entries below the
// diagonal are ignored); a row with l == u is an equality; infinite bounds are +-infinity.
// Two backends: our own primal-dual interior-point method (interior_point.hpp), and Ipopt
// (ipopt_qp.hpp), the reference. A solve returns a status, never throws.

#include <Eigen/Sparse>
#include <memory>
#include <vector>

#include "packetgrid/core/fields.hpp"

namespace packetgrid::control {

struct QpProblem {
    Eigen::SparseMatrix<double> p;  ///< n x n, upper triangle
    Eigen::VectorXd q;
    double offset = 0.0;
    Eigen::SparseMatrix<double> a;  ///< m x n
    Eigen::VectorXd l, u;           ///< m
    Eigen::VectorXd x_lower, x_upper;
    /// Optional ordering hints for structure-exploiting backends: the stage (time step) of
    /// each variable and of each row. With them the interior-point method orders its KKT
    /// system stage by stage, which makes it banded; without them it uses AMD.
    std::vector<int> var_stage, row_stage;

    Eigen::Index variables() const { return q.size(); }
    Eigen::Index rows() const { return l.size(); }
    /// Sizes agree, l <= u, x_lower <= x_upper, q and the matrices' entries finite. A
    /// refusal names the matrix, vector or entry ("p", "x_lower", "q[3]", "a(2, 0)"), its
    /// value and the rule it breaks.
    bool is_valid(core::Refusal* why = nullptr) const;
    double objective(const Eigen::VectorXd& x) const;
    /// Largest violation of a row or variable bound at x (absolute, the problem's units).
    double max_violation(const Eigen::VectorXd& x) const;
};

enum class QpStatus {
    kSolved,
    kPrimalInfeasible,
    kDualInfeasible,  ///< unbounded below
    kMaxIterations,
    kTimeLimit,
    kNumericalError,
    kInvalidProblem,
};
const char* to_string(QpStatus status);

struct QpSettings {
    /// Relative tolerance on the residuals and the complementarity gap. The interior-point
    /// method stops when the primal and dual residuals are below tolerance * (1 + scale of
    /// their terms) and the mean complementarity s'z / m is below tolerance.
    double tolerance = 1e-9;
    /// Iteration cap. A Mehrotra method needs 9-13 on the MPC QP (docs/benchmarks.md, "MPC solve").
    int max_iterations = 100;
    /// Wall-time cap per solve, milliseconds; 0 = none.
    double time_limit_ms = 0.0;

    template <class V>
    void visit(V& v) {
        v("tolerance", tolerance, {"", "QP relative tolerance"});
        v("max_iterations", max_iterations, {"", "QP iteration cap"});
        v("time_limit_ms", time_limit_ms, {"ms", "QP wall-time cap (0: none)"});
        PG_RULE(v, tolerance, tolerance > 0.0 && tolerance < 1.0);
        PG_RULE(v, max_iterations, max_iterations >= 1);
        PG_RULE(v, time_limit_ms, time_limit_ms >= 0.0);
    }
    bool is_valid(core::Refusal* why = nullptr) const { return core::check_rules(*this, why); }
};

struct QpResult {
    QpStatus status = QpStatus::kNumericalError;
    Eigen::VectorXd x;
    /// Multipliers of the rows (y, sign as in l <= A x <= u: positive when the lower bound
    /// binds) where the backend provides them.
    Eigen::VectorXd y;
    double objective = 0.0;
    int iterations = 0;
    double solve_ms = 0.0;
    /// Residuals at the returned point (primal infinity norm, problem units).
    double primal_residual = 0.0;
    double dual_residual = 0.0;
};

class QpSolver {
  public:
    virtual ~QpSolver() = default;
    /// Solves `problem`. Backends may keep analyses and buffers between calls and reuse them
    /// when the next problem has the same structure.
    virtual QpResult solve(const QpProblem& problem) = 0;
    virtual const char* name() const = 0;
};

enum class QpBackend { kInteriorPoint, kIpopt };
inline constexpr std::pair<QpBackend, const char*> kQpBackendNames[] = {
    {QpBackend::kInteriorPoint, "ipm"},
    {QpBackend::kIpopt, "ipopt"},
};
inline const char* to_string(QpBackend backend) {
    return core::enum_name<QpBackend>(kQpBackendNames, backend);
}
std::unique_ptr<QpSolver> make_qp_solver(QpBackend backend, const QpSettings& settings);

}  // namespace packetgrid::control
