// SPDX-License-Identifier: MIT
#include "packetgrid/control/ipopt_qp.hpp"

#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#include <chrono>
#include <cmath>

namespace packetgrid::control {

namespace {

using Ipopt::Index;
using Ipopt::Number;

// Beyond Ipopt's default nlp_lower/upper_bound_inf (1e19), so it reads as no bound.
constexpr double kIpoptInfinity = 1e20;

double to_ipopt(double bound) {
    return std::isinf(bound) ? std::copysign(kIpoptInfinity, bound) : bound;
}

// The QP as an Ipopt TNLP: f = 1/2 x'Px + q'x, g = A x, constant derivatives.
class QpNlp final : public Ipopt::TNLP {
  public:
    QpNlp(const QpProblem& qp, double time_limit_ms)
        : qp_(qp), time_limit_ms_(time_limit_ms), start_(std::chrono::steady_clock::now()) {}

    bool get_nlp_info(
        Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag, IndexStyleEnum& style) override {
        n = static_cast<Index>(qp_.variables());
        m = static_cast<Index>(qp_.rows());
        nnz_jac_g = static_cast<Index>(qp_.a.nonZeros());
        Index h = 0;
        for (int j = 0; j < qp_.p.outerSize(); ++j)
            for (Eigen::SparseMatrix<double>::InnerIterator it(qp_.p, j); it; ++it)
                if (it.row() <= j) ++h;
        nnz_h_lag = h;
        style = C_STYLE;
        return true;
    }
    bool get_bounds_info(
        Index n, Number* x_l, Number* x_u, Index m, Number* g_l, Number* g_u) override {
        for (Index i = 0; i < n; ++i) {
            x_l[i] = to_ipopt(qp_.x_lower[i]);
            x_u[i] = to_ipopt(qp_.x_upper[i]);
        }
        for (Index r = 0; r < m; ++r) {
            g_l[r] = to_ipopt(qp_.l[r]);
            g_u[r] = to_ipopt(qp_.u[r]);
        }
        return true;
    }
    bool get_starting_point(
        Index n, bool, Number* x, bool, Number*, Number*, Index, bool, Number*) override {
        // The projection of 0 onto the bounds; Ipopt pushes it into the interior.
        for (Index i = 0; i < n; ++i) x[i] = std::clamp(0.0, qp_.x_lower[i], qp_.x_upper[i]);
        return true;
    }
    bool eval_f(Index n, const Number* x, bool, Number& f) override {
        f = qp_.objective(Eigen::Map<const Eigen::VectorXd>(x, n));
        return true;
    }
    bool eval_grad_f(Index n, const Number* x, bool, Number* g) override {
        const Eigen::Map<const Eigen::VectorXd> xv(x, n);
        Eigen::Map<Eigen::VectorXd>(g, n) = qp_.p.selfadjointView<Eigen::Upper>() * xv + qp_.q;
        return true;
    }
    bool eval_g(Index n, const Number* x, bool, Index m, Number* g) override {
        Eigen::Map<Eigen::VectorXd>(g, m) = qp_.a * Eigen::Map<const Eigen::VectorXd>(x, n);
        return true;
    }
    bool eval_jac_g(Index,
                    const Number*,
                    bool,
                    Index,
                    Index,
                    Index* rows,
                    Index* cols,
                    Number* values) override {
        Index k = 0;
        for (int j = 0; j < qp_.a.outerSize(); ++j)
            for (Eigen::SparseMatrix<double>::InnerIterator it(qp_.a, j); it; ++it, ++k) {
                if (values) {
                    values[k] = it.value();
                } else {
                    rows[k] = static_cast<Index>(it.row());
                    cols[k] = j;
                }
            }
        return true;
    }
    bool eval_h(Index,
                const Number*,
                bool,
                Number obj_factor,
                Index,
                const Number*,
                bool,
                Index,
                Index* rows,
                Index* cols,
                Number* values) override {
        // Ipopt wants the lower triangle; P's upper triangle transposed is that.
        Index k = 0;
        for (int j = 0; j < qp_.p.outerSize(); ++j)
            for (Eigen::SparseMatrix<double>::InnerIterator it(qp_.p, j); it; ++it) {
                if (it.row() > j) continue;
                if (values) {
                    values[k] = obj_factor * it.value();
                } else {
                    rows[k] = j;
                    cols[k] = static_cast<Index>(it.row());
                }
                ++k;
            }
        return true;
    }
    bool intermediate_callback(Ipopt::AlgorithmMode,
                               Index,
                               Number,
                               Number,
                               Number,
                               Number,
                               Number,
                               Number,
                               Number,
                               Number,
                               Index,
                               const Ipopt::IpoptData*,
                               Ipopt::IpoptCalculatedQuantities*) override {
        // Ipopt 3.11 has a CPU-time cap only; the wall-time cap is ours.
        if (time_limit_ms_ <= 0.0) return true;
        const double ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_)
                .count();
        timed_out_ = ms > time_limit_ms_;
        return !timed_out_;
    }
    void finalize_solution(Ipopt::SolverReturn status,
                           Index n,
                           const Number* x,
                           const Number*,
                           const Number*,
                           Index m,
                           const Number*,
                           const Number* lambda,
                           Number obj,
                           const Ipopt::IpoptData*,
                           Ipopt::IpoptCalculatedQuantities*) override {
        status_ = status;
        x_ = Eigen::Map<const Eigen::VectorXd>(x, n);
        // Ipopt's lambda is the multiplier of g in L = f + lambda' g; ours is positive when a
        // lower bound binds, hence the sign.
        y_ = -Eigen::Map<const Eigen::VectorXd>(lambda, m);
        objective_ = obj;
    }

    Ipopt::SolverReturn status_ = Ipopt::UNASSIGNED;
    bool timed_out_ = false;
    Eigen::VectorXd x_, y_;
    double objective_ = 0.0;

  private:
    const QpProblem& qp_;
    double time_limit_ms_;
    std::chrono::steady_clock::time_point start_;
};

QpStatus map_status(Ipopt::SolverReturn s, bool timed_out) {
    switch (s) {
        case Ipopt::SUCCESS:
        case Ipopt::STOP_AT_ACCEPTABLE_POINT:
            return QpStatus::kSolved;
        case Ipopt::MAXITER_EXCEEDED:
            return QpStatus::kMaxIterations;
        case Ipopt::CPUTIME_EXCEEDED:
            return QpStatus::kTimeLimit;
        case Ipopt::LOCAL_INFEASIBILITY:
            return QpStatus::kPrimalInfeasible;
        case Ipopt::DIVERGING_ITERATES:
            return QpStatus::kDualInfeasible;
        case Ipopt::USER_REQUESTED_STOP:
            return timed_out ? QpStatus::kTimeLimit : QpStatus::kNumericalError;
        default:
            return QpStatus::kNumericalError;
    }
}

}  // namespace

IpoptQpSolver::IpoptQpSolver(QpSettings settings, bool mehrotra)
    : settings_(settings), mehrotra_(mehrotra) {}

QpResult IpoptQpSolver::solve(const QpProblem& problem) {
    const auto start = std::chrono::steady_clock::now();
    QpResult result;
    if (!problem.is_valid()) {
        result.status = QpStatus::kInvalidProblem;
        return result;
    }
    Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
    auto& o = *app->Options();
    o.SetIntegerValue("print_level", 0);
    o.SetStringValue("sb", "yes");
    o.SetNumericValue("tol", settings_.tolerance);
    // An "acceptable" stop must still be within 10x the tolerance to count as solved.
    o.SetNumericValue("acceptable_tol", 10.0 * settings_.tolerance);
    o.SetNumericValue("acceptable_constr_viol_tol", 10.0 * settings_.tolerance);
    o.SetNumericValue("acceptable_dual_inf_tol", 10.0 * settings_.tolerance);
    o.SetNumericValue("acceptable_compl_inf_tol", 10.0 * settings_.tolerance);
    o.SetIntegerValue("max_iter", settings_.max_iterations);
    o.SetStringValue("hessian_constant", "yes");
    o.SetStringValue("jac_c_constant", "yes");
    o.SetStringValue("jac_d_constant", "yes");
    if (mehrotra_) o.SetStringValue("mehrotra_algorithm", "yes");
    // Ipopt relaxes every bound by 1e-8 by default; with exact-penalty slacks priced at 1e5
    // per unit that alone moves the objective by 1e-6 relative. Both backends solve the
    // same problem only without it.
    o.SetNumericValue("bound_relax_factor", 0.0);
    if (app->Initialize() != Ipopt::Solve_Succeeded) {
        result.status = QpStatus::kNumericalError;
        return result;
    }
    Ipopt::SmartPtr<QpNlp> nlp = new QpNlp(problem, settings_.time_limit_ms);
    app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(GetRawPtr(nlp)));
    result.status = map_status(nlp->status_, nlp->timed_out_);
    result.x = nlp->x_;
    result.y = nlp->y_;
    result.objective = result.x.size() ? problem.objective(result.x) : 0.0;
    if (IsValid(app->Statistics())) result.iterations = app->Statistics()->IterationCount();
    if (result.x.size()) result.primal_residual = problem.max_violation(result.x);
    result.solve_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    return result;
}

}  // namespace packetgrid::control
