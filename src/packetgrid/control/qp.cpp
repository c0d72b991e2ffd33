// SPDX-License-Identifier: MIT
#include "packetgrid/control/qp.hpp"

#include <fmt/format.h>

#include <cmath>

#include "packetgrid/control/interior_point.hpp"
#include "packetgrid/control/ipopt_qp.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"

namespace packetgrid::control {

bool QpProblem::is_valid(std::string* why) const {
    auto refuse = [&](const std::string& text) {
        if (why) *why = text;
        return false;
    };
    const Eigen::Index n = q.size(), m = l.size();
    if (p.rows() != n || p.cols() != n)
        return refuse(fmt::format("P is {}x{}, expected {}x{}", p.rows(), p.cols(), n, n));
    if (a.rows() != m || a.cols() != n || u.size() != m)
        return refuse(fmt::format("A is {}x{} with {} / {} bounds, expected {} rows x {}", a.rows(),
                                  a.cols(), l.size(), u.size(), m, n));
    if (x_lower.size() != n || x_upper.size() != n)
        return refuse("x_lower / x_upper do not have one entry per variable");
    if (!var_stage.empty() && static_cast<Eigen::Index>(var_stage.size()) != n)
        return refuse("var_stage does not have one entry per variable");
    if (!row_stage.empty() && static_cast<Eigen::Index>(row_stage.size()) != m)
        return refuse("row_stage does not have one entry per row");
    for (Eigen::Index i = 0; i < n; ++i) {
        if (!std::isfinite(q[i])) return refuse(fmt::format("q[{}] = {} is not finite", i, q[i]));
        if (std::isnan(x_lower[i]) || std::isnan(x_upper[i]) || !(x_lower[i] <= x_upper[i]))
            return refuse(
                fmt::format("variable {} has bounds [{}, {}]", i, x_lower[i], x_upper[i]));
    }
    for (Eigen::Index r = 0; r < m; ++r)
        if (std::isnan(l[r]) || std::isnan(u[r]) || !(l[r] <= u[r]))
            return refuse(fmt::format("row {} has bounds [{}, {}]", r, l[r], u[r]));
    for (Eigen::Index k = 0; k < p.nonZeros(); ++k)
        if (!std::isfinite(p.valuePtr()[k])) return refuse("P has a value that is not finite");
    for (Eigen::Index k = 0; k < a.nonZeros(); ++k)
        if (!std::isfinite(a.valuePtr()[k])) return refuse("A has a value that is not finite");
    return true;
}

double QpProblem::objective(const Eigen::VectorXd& x) const {
    const Eigen::VectorXd px = p.selfadjointView<Eigen::Upper>() * x;
    return 0.5 * x.dot(px) + q.dot(x) + offset;
}

double QpProblem::max_violation(const Eigen::VectorXd& x) const {
    const Eigen::VectorXd ax = a * x;
    double v = 0.0;
    for (Eigen::Index r = 0; r < ax.size(); ++r) v = std::max({v, l[r] - ax[r], ax[r] - u[r]});
    for (Eigen::Index i = 0; i < x.size(); ++i)
        v = std::max({v, x_lower[i] - x[i], x[i] - x_upper[i]});
    return v;
}

const char* to_string(QpStatus status) {
    switch (status) {
        case QpStatus::kSolved:
            return "solved";
        case QpStatus::kPrimalInfeasible:
            return "primal_infeasible";
        case QpStatus::kDualInfeasible:
            return "dual_infeasible";
        case QpStatus::kMaxIterations:
            return "max_iterations";
        case QpStatus::kTimeLimit:
            return "time_limit";
        case QpStatus::kNumericalError:
            return "numerical_error";
        case QpStatus::kInvalidProblem:
            return "invalid_problem";
    }
    return "unknown";
}

std::unique_ptr<QpSolver> make_qp_solver(QpBackend backend, const QpSettings& settings) {
    core::require_valid(settings, "QP settings");
    if (backend == QpBackend::kIpopt) return std::make_unique<IpoptQpSolver>(settings);
    return std::make_unique<InteriorPointSolver>(settings);
}

}  // namespace packetgrid::control
