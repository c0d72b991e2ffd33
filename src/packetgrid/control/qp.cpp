// SPDX-License-Identifier: MIT
#include "packetgrid/control/qp.hpp"

#include <fmt/format.h>

#include <cmath>
#include <string>
#include <utility>

#include "packetgrid/control/interior_point.hpp"
#include "packetgrid/control/ipopt_qp.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"

namespace packetgrid::control {

namespace {

// Records the refusal into `why` (when given) and returns false.
bool refused(core::Refusal* why, std::string key, std::string value, std::string rule) {
    if (why != nullptr) *why = core::Refusal::of(std::move(key), std::move(value), std::move(rule));
    return false;
}

std::string dimensions(const Eigen::SparseMatrix<double>& matrix) {
    return fmt::format("{}x{}", matrix.rows(), matrix.cols());
}

// One entry per variable (q's size, n) or per row (l's size, m), or none where that is
// allowed (the stage hints).
bool sizes_agree(const QpProblem& qp, core::Refusal* why) {
    const Eigen::Index n = qp.variables(), m = qp.rows();
    if (qp.p.rows() != n || qp.p.cols() != n)
        return refused(why, "p", dimensions(qp.p), fmt::format("p is n x n, n = q.size() = {}", n));
    if (qp.a.rows() != m || qp.a.cols() != n)
        return refused(why, "a", dimensions(qp.a),
                       fmt::format("a is m x n, m = l.size() = {}, n = q.size() = {}", m, n));
    auto one_each = [&](const char* key, std::size_t size, Eigen::Index expected, const char* per) {
        return refused(why, key, fmt::format("[{} values]", size),
                       fmt::format("{}.size() == {}.size() = {}", key, per, expected));
    };
    if (qp.u.size() != m) return one_each("u", static_cast<std::size_t>(qp.u.size()), m, "l");
    if (qp.x_lower.size() != n)
        return one_each("x_lower", static_cast<std::size_t>(qp.x_lower.size()), n, "q");
    if (qp.x_upper.size() != n)
        return one_each("x_upper", static_cast<std::size_t>(qp.x_upper.size()), n, "q");
    if (!qp.var_stage.empty() && static_cast<Eigen::Index>(qp.var_stage.size()) != n)
        return one_each("var_stage", qp.var_stage.size(), n, "q");
    if (!qp.row_stage.empty() && static_cast<Eigen::Index>(qp.row_stage.size()) != m)
        return one_each("row_stage", qp.row_stage.size(), m, "l");
    return true;
}

// lower <= upper, which NaN fails (infinities are allowed: a free side). The keys are written
// only for a refusal: this runs on every bound of every solve.
bool bound_pair_is_valid(const char* lower_name,
                         const char* upper_name,
                         Eigen::Index k,
                         double lower,
                         double upper,
                         core::Refusal* why) {
    if (lower <= upper) return true;
    const std::string lower_key = fmt::format("{}[{}]", lower_name, k);
    const std::string upper_key = fmt::format("{}[{}]", upper_name, k);
    if (std::isnan(lower)) return refused(why, lower_key, "nan", lower_key + " is not NaN");
    if (std::isnan(upper)) return refused(why, upper_key, "nan", upper_key + " is not NaN");
    return refused(why, lower_key, core::value_text(lower),
                   fmt::format("{} <= {} = {}", lower_key, upper_key, core::value_text(upper)));
}

bool entries_are_finite(const char* name,
                        const Eigen::SparseMatrix<double>& matrix,
                        core::Refusal* why) {
    for (Eigen::Index j = 0; j < matrix.outerSize(); ++j)
        for (Eigen::SparseMatrix<double>::InnerIterator it(matrix, j); it; ++it)
            if (!std::isfinite(it.value())) {
                const std::string key = fmt::format("{}({}, {})", name, it.row(), it.col());
                return refused(why, key, core::value_text(it.value()), key + " is finite");
            }
    return true;
}

}  // namespace

bool QpProblem::is_valid(core::Refusal* why) const {
    if (!sizes_agree(*this, why)) return false;
    for (Eigen::Index i = 0; i < q.size(); ++i) {
        if (!std::isfinite(q[i])) {
            const std::string key = fmt::format("q[{}]", i);
            return refused(why, key, core::value_text(q[i]), key + " is finite");
        }
        if (!bound_pair_is_valid("x_lower", "x_upper", i, x_lower[i], x_upper[i], why))
            return false;
    }
    for (Eigen::Index r = 0; r < l.size(); ++r)
        if (!bound_pair_is_valid("l", "u", r, l[r], u[r], why)) return false;
    return entries_are_finite("p", p, why) && entries_are_finite("a", a, why);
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
