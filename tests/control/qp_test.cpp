// SPDX-License-Identifier: MIT
// The QP layer: our interior-point method against Ipopt on random convex QPs, an LP, a QP
// with equalities only, and infeasible and invalid problems.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "packetgrid/control/interior_point.hpp"
#include "packetgrid/control/ipopt_qp.hpp"
#include "packetgrid/core/errors.hpp"

namespace packetgrid::control {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A random feasible QP: P = B'B (rank deficient when `rank` < n, so some directions are
// linear only), rows through a known interior point x0 so that the problem is feasible, a
// mix of equalities, two-sided and one-sided rows, and variable bounds.
QpProblem random_qp(std::mt19937& rng, int n, int m, int rank) {
    std::normal_distribution<double> g;
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    Eigen::MatrixXd b(rank, n);
    for (int i = 0; i < rank; ++i)
        for (int j = 0; j < n; ++j) b(i, j) = u01(rng) < 0.3 ? g(rng) : 0.0;
    Eigen::MatrixXd p = b.transpose() * b;
    QpProblem qp;
    qp.p = p.triangularView<Eigen::Upper>().toDenseMatrix().sparseView();
    qp.q.resize(n);
    for (int j = 0; j < n; ++j) qp.q[j] = g(rng);
    Eigen::VectorXd x0(n);
    for (int j = 0; j < n; ++j) x0[j] = g(rng);
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(m, n);
    for (int r = 0; r < m; ++r)
        for (int j = 0; j < n; ++j)
            if (u01(rng) < 0.25) a(r, j) = g(rng);
    qp.a = a.sparseView();
    const Eigen::VectorXd ax0 = a * x0;
    qp.l.resize(m);
    qp.u.resize(m);
    for (int r = 0; r < m; ++r) {
        const double kind = u01(rng);
        if (kind < 0.15) {
            qp.l[r] = qp.u[r] = ax0[r];
        } else if (kind < 0.5) {
            qp.l[r] = ax0[r] - u01(rng);
            qp.u[r] = ax0[r] + u01(rng);
        } else if (kind < 0.75) {
            qp.l[r] = ax0[r] - 0.1 * u01(rng);
            qp.u[r] = kInf;
        } else {
            qp.l[r] = -kInf;
            qp.u[r] = ax0[r] + 0.1 * u01(rng);
        }
    }
    // Bounds keep every direction bounded, so the QP has a minimizer even where P is flat.
    qp.x_lower = (x0.array() - 1.0 - Eigen::ArrayXd::Random(n).abs()).matrix();
    qp.x_upper = (x0.array() + 1.0 + Eigen::ArrayXd::Random(n).abs()).matrix();
    return qp;
}

TEST(InteriorPoint, MatchesIpoptOnRandomQps) {
    std::mt19937 rng(7);
    // Ipopt at 1e-10 is the reference; our method stops at its default 1e-9.
    QpSettings tight;
    tight.tolerance = 1e-10;
    InteriorPointSolver ipm;
    IpoptQpSolver ipopt(tight);
    for (int trial = 0; trial < 40; ++trial) {
        const int n = 5 + trial % 30, m = 3 + (trial * 7) % 40;
        const auto qp = random_qp(rng, n, m, trial % 3 == 0 ? n / 2 : n);
        const auto a = ipm.solve(qp);
        const auto b = ipopt.solve(qp);
        ASSERT_EQ(a.status, QpStatus::kSolved)
            << "trial " << trial << " it " << a.iterations << " pres " << a.primal_residual
            << " dres " << a.dual_residual << " ipopt " << to_string(b.status);
        ASSERT_EQ(b.status, QpStatus::kSolved) << "trial " << trial;
        // Both stop at 1e-10 relative; 1e-6 relative is the agreement bound and
        // leaves room for Ipopt's bound relaxation (1e-8 of each bound).
        EXPECT_NEAR(a.objective, b.objective, 1e-6 * std::max(1.0, std::abs(b.objective)))
            << "trial " << trial;
        EXPECT_LT(qp.max_violation(a.x), 1e-7) << "trial " << trial;
        EXPECT_LT(a.iterations, 40) << "trial " << trial;
    }
}

TEST(InteriorPoint, SolvesAnLpAndAnEqualityQp) {
    // LP: min -x - y, x + 2y <= 4, 3x + y <= 6, x, y >= 0 -> (1.6, 1.2), f = -2.8.
    QpProblem lp;
    lp.p.resize(2, 2);
    lp.q = Eigen::Vector2d(-1, -1);
    Eigen::MatrixXd a(2, 2);
    a << 1, 2, 3, 1;
    lp.a = a.sparseView();
    lp.l = Eigen::Vector2d(-kInf, -kInf);
    lp.u = Eigen::Vector2d(4, 6);
    lp.x_lower = Eigen::Vector2d(0, 0);
    lp.x_upper = Eigen::Vector2d(kInf, kInf);
    InteriorPointSolver ipm;
    auto r = ipm.solve(lp);
    ASSERT_EQ(r.status, QpStatus::kSolved);
    EXPECT_NEAR(r.x[0], 1.6, 1e-7);  // vertex to the IPM's tolerance
    EXPECT_NEAR(r.x[1], 1.2, 1e-7);
    EXPECT_NEAR(r.objective, -2.8, 1e-8);

    // min x^2 + y^2 subject to x + y = 1: (0.5, 0.5), no inequalities at all.
    QpProblem eq;
    Eigen::MatrixXd p = 2.0 * Eigen::Matrix2d::Identity();
    eq.p = p.sparseView();
    eq.q = Eigen::Vector2d::Zero();
    Eigen::MatrixXd ae(1, 2);
    ae << 1, 1;
    eq.a = ae.sparseView();
    eq.l = eq.u = Eigen::VectorXd::Ones(1);
    eq.x_lower = Eigen::Vector2d(-kInf, -kInf);
    eq.x_upper = Eigen::Vector2d(kInf, kInf);
    r = ipm.solve(eq);
    ASSERT_EQ(r.status, QpStatus::kSolved);
    EXPECT_NEAR(r.x[0], 0.5, 1e-9);
    EXPECT_NEAR(r.y[0], 1.0, 1e-7);  // f* = b^2 / 2, so y = df*/db = b = 1
}

TEST(InteriorPoint, ReportsInfeasibilityWithinItsCaps) {
    // x + y >= 3 with 0 <= x, y <= 1.
    QpProblem qp;
    Eigen::MatrixXd p = Eigen::Matrix2d::Identity();
    qp.p = p.sparseView();
    qp.q = Eigen::Vector2d::Zero();
    Eigen::MatrixXd a(1, 2);
    a << 1, 1;
    qp.a = a.sparseView();
    qp.l = Eigen::VectorXd::Constant(1, 3.0);
    qp.u = Eigen::VectorXd::Constant(1, kInf);
    qp.x_lower = Eigen::Vector2d(0, 0);
    qp.x_upper = Eigen::Vector2d(1, 1);
    QpSettings s;
    s.max_iterations = 200;
    InteriorPointSolver ipm(s);
    const auto r = ipm.solve(qp);
    EXPECT_EQ(r.status, QpStatus::kPrimalInfeasible) << to_string(r.status);
    EXPECT_LT(r.iterations, 200);
}

TEST(InteriorPoint, RefusesAnInvalidProblem) {
    QpProblem qp;
    qp.p.resize(1, 1);
    qp.q = Eigen::VectorXd::Constant(1, std::nan(""));
    qp.a.resize(0, 1);
    qp.x_lower = Eigen::VectorXd::Zero(1);
    qp.x_upper = Eigen::VectorXd::Ones(1);
    core::Refusal why;
    EXPECT_FALSE(qp.is_valid(&why));
    EXPECT_EQ(why.key, "q[0]");
    EXPECT_EQ(why.value, "nan");
    EXPECT_EQ(why.message(), "q[0] = nan violates q[0] is finite");
    InteriorPointSolver ipm;
    EXPECT_EQ(ipm.solve(qp).status, QpStatus::kInvalidProblem);
    IpoptQpSolver ipopt;
    EXPECT_EQ(ipopt.solve(qp).status, QpStatus::kInvalidProblem);
}

// A size mismatch is refused with the matrix or vector as the key and its size as the value.
TEST(QpProblem, RefusesMismatchedSizesNamingTheMatrixOrVector) {
    std::mt19937 rng(5);
    const QpProblem valid = random_qp(rng, 4, 3, 4);
    ASSERT_TRUE(valid.is_valid());
    core::Refusal why;

    QpProblem qp = valid;
    qp.p.resize(3, 4);
    EXPECT_FALSE(qp.is_valid(&why));
    EXPECT_EQ(why.key, "p");
    EXPECT_EQ(why.value, "3x4");
    EXPECT_EQ(why.rule, "p is n x n, n = q.size() = 4");

    qp = valid;
    qp.a.resize(3, 5);
    EXPECT_FALSE(qp.is_valid(&why));
    EXPECT_EQ(why.key, "a");
    EXPECT_EQ(why.value, "3x5");

    qp = valid;
    qp.x_lower.resize(2);
    EXPECT_FALSE(qp.is_valid(&why));
    EXPECT_EQ(why.message(), "x_lower = [2 values] violates x_lower.size() == q.size() = 4");

    qp = valid;
    qp.l[1] = 2.5;
    qp.u[1] = 1.5;
    EXPECT_FALSE(qp.is_valid(&why));
    EXPECT_EQ(why.message(), "l[1] = 2.5 violates l[1] <= u[1] = 1.5");
}

TEST(InteriorPoint, ReusesItsSymbolicAnalysisForTheSameStructure) {
    std::mt19937 rng(3);
    auto qp = random_qp(rng, 20, 15, 20);
    InteriorPointSolver ipm;
    ASSERT_EQ(ipm.solve(qp).status, QpStatus::kSolved);
    qp.q *= 0.5;  // new values, same structure
    qp.x_upper.array() += 0.1;
    ASSERT_EQ(ipm.solve(qp).status, QpStatus::kSolved);
    EXPECT_EQ(ipm.symbolic_analyses(), 1);
}

}  // namespace
}  // namespace packetgrid::control
