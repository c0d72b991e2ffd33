// SPDX-License-Identifier: MIT
#include "packetgrid/control/interior_point.hpp"

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>

namespace packetgrid::control {

namespace {

// Quasi-definite regularization of the KKT matrix; iterative refinement removes its effect
// on the step (Friedlander & Orban, Math. Prog. Comp. 4:71-107, 2012).
constexpr double kPrimalRegularization = 1e-9;
constexpr double kDualRegularization = 1e-9;
constexpr int kRefinementSteps = 2;
// A refined solution's residual, relative to max(1, |rhs|_inf), that needs no correction.
constexpr double kRefinementTolerance = 1e-13;
// Fraction of the way to the boundary a step may go.
constexpr double kStepToBoundary = 0.995;
// Multipliers this large with the primal residual still open mean there is no feasible point.
constexpr double kInfeasibleMultiplier = 1e9;
constexpr double kUnboundedPrimal = 1e12;

// One one-sided constraint sign * (row r of A, or variable j) - d >= 0.
struct OneSided {
    int row = -1;  ///< row of A, or -1 for a variable bound
    int var = -1;
    double sign = 1.0;
    double d = 0.0;
};

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
    return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

double inf_norm(const Eigen::VectorXd& v) {
    return v.size() ? v.lpNorm<Eigen::Infinity>() : 0.0;
}

// Largest alpha in (0, 1] with v + alpha dv >= 0.
double max_step(const Eigen::VectorXd& v, const Eigen::VectorXd& dv) {
    double alpha = 1.0;
    for (Eigen::Index k = 0; k < v.size(); ++k)
        if (dv[k] < 0.0) alpha = std::min(alpha, -v[k] / dv[k]);
    return alpha;
}

std::vector<int> to_vector(const int* p, Eigen::Index size) {
    return std::vector<int>(p, p + size);
}

std::vector<std::uint8_t> bound_kinds(const Eigen::VectorXd& lo, const Eigen::VectorXd& hi) {
    std::vector<std::uint8_t> k(static_cast<std::size_t>(lo.size()));
    for (Eigen::Index i = 0; i < lo.size(); ++i) {
        const bool eq = lo[i] == hi[i];
        k[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(
            eq ? 4 : (std::isfinite(lo[i]) ? 1 : 0) | (std::isfinite(hi[i]) ? 2 : 0));
    }
    return k;
}

}  // namespace

using RowIterator = Eigen::SparseMatrix<double, Eigen::RowMajor>::InnerIterator;

struct InteriorPointSolver::Impl {
    QpSettings settings;
    int analyses = 0;

    // Structure of the cached problem (what decides the index maps below).
    std::vector<int> p_outer, p_inner, a_outer, a_inner, var_stage, row_stage;
    std::vector<std::uint8_t> row_kind, var_kind;  // bit 0: finite lower, bit 1: finite upper

    Eigen::Index n = 0, m = 0, meq = 0;
    std::vector<int> eq_rows, eq_of_row;  // eq_of_row[r] = equality index or -1
    std::vector<OneSided> cons;
    Eigen::SparseMatrix<double, Eigen::RowMajor> a_rows;
    std::vector<int> pos_var, pos_eq;  // position in the KKT unknowns

    // KKT matrix (upper triangle, permuted) and where each term goes into its values.
    Eigen::SparseMatrix<double> kkt;
    std::vector<double> kkt_base;  // P, A_eq, regularization
    std::vector<int> p_slot;       // per nonzero of P (column-major order)
    std::vector<int> aeq_slot;     // per nonzero of a_rows on equality rows (row-major order)
    std::vector<int> var_diag_slot, eq_diag_slot;
    std::vector<int> ineq_rows;             // rows of A with a finite lower or upper bound
    std::vector<int> prod_ptr, prod_slot;   // per inequality row: its outer-product entries
    std::vector<double> prod_coef;          // a_ri * a_rj
    std::vector<int> kkt_outer, kkt_inner;  // pattern the factorization was analyzed for
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Upper, Eigen::NaturalOrdering<int>>
        ldlt;

    // Work vectors.
    Eigen::VectorXd b, w_row, d_row, d_var, rhs, sol, res;
    // The current solve's start (for the time cap) and the scale of its primal residual.
    Clock::time_point start;
    double primal_scale = 0.0;

    bool same_structure(const QpProblem& qp) const;
    bool has_stage_hints() const { return !var_stage.empty() && !row_stage.empty(); }
    // Positions in the KKT unknowns of variable j and of equality e; equality e's row of A.
    int var_pos(Eigen::Index j) const { return pos_var[static_cast<std::size_t>(j)]; }
    int eq_pos(Eigen::Index e) const { return pos_eq[static_cast<std::size_t>(e)]; }
    int eq_row(Eigen::Index e) const { return eq_rows[static_cast<std::size_t>(e)]; }

    // setup(): the index maps and the KKT pattern of a new structure, in the order it runs them.
    void setup(const QpProblem& qp);
    void record_structure(const QpProblem& qp);
    void classify_rows();
    void order_unknowns();
    std::vector<Eigen::Triplet<double>> kkt_pattern(const QpProblem& qp) const;
    void renumber_by_amd(std::vector<Eigen::Triplet<double>>& pattern);
    int kkt_slot(int i, int j) const;
    void locate_matrix_slots(const QpProblem& qp);
    void locate_product_slots();
    void list_one_sided_constraints();
    void analyze_if_new_pattern();

    void refresh_values(const QpProblem& qp);
    bool factor(const Eigen::VectorXd& s, const Eigen::VectorXd& z);
    void solve_kkt(const Eigen::VectorXd& rhs_in, Eigen::VectorXd& out);
    // c = C x (from A x and x). C' v = A' w_row + (variable part): scatter_ct writes w_row
    // and adds the variable part into out; the caller applies A' once, with anything else
    // it adds to w_row (the equality multipliers).
    void c_times(const Eigen::VectorXd& ax, const Eigen::VectorXd& x, Eigen::VectorXd& c) const;
    void scatter_ct(const Eigen::VectorXd& v, Eigen::VectorXd& out);
    void ct_times(const Eigen::VectorXd& v, Eigen::VectorXd& out) {
        scatter_ct(v, out);
        out.noalias() += a_rows.transpose() * w_row;
    }

    // A Newton step in (x, y, s, z).
    struct Step {
        Eigen::VectorXd dx, dy, ds, dz;
    };
    // One solve's iterate: x, the equality multipliers y, the slacks s and multipliers z of
    // the one-sided constraints, their constants d, the residuals at the iterate (rd dual, rp
    // equality rows, rc one-sided), the predictor's and the corrector's steps and the work
    // vectors.
    struct Iterate {
        Eigen::VectorXd x, y, s, z, d;
        Eigen::VectorXd ax, cx, px, rd, rp, rc, rsz, tmp, top, wz;
        Step affine, step;
    };
    // What an iteration's stopping tests read.
    struct Measures {
        double objective, primal_residual, dual_residual, gap, mu, dual_scale;
    };

    // run(): a solve, in the order it runs the steps.
    QpResult run(const QpProblem& qp);
    Iterate first_iterate() const;
    void starting_point(const QpProblem& qp, Iterate& it);
    QpStatus iterate_until_stop(const QpProblem& qp, Iterate& it, QpResult& result);
    double residuals(const QpProblem& qp, Iterate& it);
    Measures measure(const QpProblem& qp, Iterate& it);
    std::optional<QpStatus> stop_status(const Measures& at, const Iterate& it, int iter) const;
    bool mehrotra_step(Iterate& it, const Measures& at);
    void newton(const Eigen::VectorXd& r_sz, Iterate& it, Step& out);
    void write_multipliers(const Iterate& it, QpResult& result) const;
};

bool InteriorPointSolver::Impl::same_structure(const QpProblem& qp) const {
    auto same = [](const std::vector<int>& v, const int* p, Eigen::Index size) {
        return static_cast<Eigen::Index>(v.size()) == size && std::equal(v.begin(), v.end(), p);
    };
    return n == qp.variables() && m == qp.rows() &&
           same(p_outer, qp.p.outerIndexPtr(), qp.p.outerSize() + 1) &&
           same(p_inner, qp.p.innerIndexPtr(), qp.p.nonZeros()) &&
           same(a_outer, qp.a.outerIndexPtr(), qp.a.outerSize() + 1) &&
           same(a_inner, qp.a.innerIndexPtr(), qp.a.nonZeros()) && var_stage == qp.var_stage &&
           row_stage == qp.row_stage && row_kind == bound_kinds(qp.l, qp.u) &&
           var_kind == bound_kinds(qp.x_lower, qp.x_upper);
}

void InteriorPointSolver::Impl::setup(const QpProblem& qp) {
    record_structure(qp);
    classify_rows();
    order_unknowns();
    std::vector<Eigen::Triplet<double>> pattern = kkt_pattern(qp);
    if (!has_stage_hints()) renumber_by_amd(pattern);
    const Eigen::Index dim = n + meq;
    kkt.resize(dim, dim);
    kkt.setFromTriplets(pattern.begin(), pattern.end());
    kkt.makeCompressed();
    locate_matrix_slots(qp);
    locate_product_slots();
    list_one_sided_constraints();
    analyze_if_new_pattern();
}

// What same_structure() compares the next problem with.
void InteriorPointSolver::Impl::record_structure(const QpProblem& qp) {
    n = qp.variables();
    m = qp.rows();
    p_outer = to_vector(qp.p.outerIndexPtr(), qp.p.outerSize() + 1);
    p_inner = to_vector(qp.p.innerIndexPtr(), qp.p.nonZeros());
    a_outer = to_vector(qp.a.outerIndexPtr(), qp.a.outerSize() + 1);
    a_inner = to_vector(qp.a.innerIndexPtr(), qp.a.nonZeros());
    var_stage = qp.var_stage;
    row_stage = qp.row_stage;
    row_kind = bound_kinds(qp.l, qp.u);
    var_kind = bound_kinds(qp.x_lower, qp.x_upper);
    a_rows = qp.a;
}

// Equality rows enter the KKT matrix as rows of their own; rows with a finite bound become
// one-sided constraints, condensed into the variables' block; free rows drop out.
void InteriorPointSolver::Impl::classify_rows() {
    eq_rows.clear();
    ineq_rows.clear();
    eq_of_row.assign(static_cast<std::size_t>(m), -1);
    for (int r = 0; r < m; ++r) {
        const auto kind = row_kind[static_cast<std::size_t>(r)];
        if (kind == 4) {
            eq_of_row[static_cast<std::size_t>(r)] = static_cast<int>(eq_rows.size());
            eq_rows.push_back(r);
        } else if (kind != 0) {
            ineq_rows.push_back(r);
        }
    }
    meq = static_cast<Eigen::Index>(eq_rows.size());
}

// Positions of the KKT unknowns: by stage (variables, then that stage's equality rows) with
// hints, which makes the matrix banded; in unknown order otherwise, for AMD to renumber.
void InteriorPointSolver::Impl::order_unknowns() {
    const Eigen::Index dim = n + meq;
    std::vector<int> order(static_cast<std::size_t>(dim));
    std::iota(order.begin(), order.end(), 0);
    if (has_stage_hints()) {
        auto stage = [&](int u) {
            return u < n ? var_stage[static_cast<std::size_t>(u)]
                         : row_stage[static_cast<std::size_t>(eq_row(u - n))];
        };
        std::stable_sort(order.begin(), order.end(), [&](int x, int y) {
            return std::pair(stage(x), x >= n) < std::pair(stage(y), y >= n);
        });
    }
    pos_var.assign(static_cast<std::size_t>(n), 0);
    pos_eq.assign(static_cast<std::size_t>(meq), 0);
    for (Eigen::Index k = 0; k < dim; ++k) {
        const int u = order[static_cast<std::size_t>(k)];
        if (u < n)
            pos_var[static_cast<std::size_t>(u)] = static_cast<int>(k);
        else
            pos_eq[static_cast<std::size_t>(u - n)] = static_cast<int>(k);
    }
}

// The upper triangle's entries at the current positions: P and the variables' diagonal, the
// equality rows of A with their diagonal, and the outer product of every inequality row
// (the condensed C' (Z/S) C).
std::vector<Eigen::Triplet<double>> InteriorPointSolver::Impl::kkt_pattern(
    const QpProblem& qp) const {
    std::vector<Eigen::Triplet<double>> pattern;
    auto add = [&](int i, int j) { pattern.emplace_back(std::min(i, j), std::max(i, j), 0.0); };
    for (int j = 0; j < n; ++j) {
        add(var_pos(j), var_pos(j));
        for (Eigen::SparseMatrix<double>::InnerIterator it(qp.p, j); it; ++it)
            if (it.row() <= j) add(var_pos(it.row()), var_pos(j));
    }
    for (int e = 0; e < meq; ++e) {
        const int pe = eq_pos(e);
        add(pe, pe);
        for (RowIterator it(a_rows, eq_row(e)); it; ++it) add(var_pos(it.col()), pe);
    }
    for (int r : ineq_rows)
        for (RowIterator i(a_rows, r); i; ++i)
            for (RowIterator j(a_rows, r); j; ++j) add(var_pos(i.col()), var_pos(j.col()));
    return pattern;
}

// Without stage hints: AMD on the symmetric pattern, then the pattern and the positions
// renumbered.
void InteriorPointSolver::Impl::renumber_by_amd(std::vector<Eigen::Triplet<double>>& pattern) {
    const Eigen::Index dim = n + meq;
    Eigen::SparseMatrix<double> sym(dim, dim);
    std::vector<Eigen::Triplet<double>> both;
    for (const auto& t : pattern) {
        both.emplace_back(t.row(), t.col(), 1.0);
        both.emplace_back(t.col(), t.row(), 1.0);
    }
    sym.setFromTriplets(both.begin(), both.end());
    Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> perm;
    Eigen::AMDOrdering<int> amd;
    amd(sym, perm);
    // perm maps new index -> old index in Eigen's convention (P^-1); invert it.
    std::vector<int> new_of_old(static_cast<std::size_t>(dim));
    for (Eigen::Index k = 0; k < dim; ++k)
        new_of_old[static_cast<std::size_t>(perm.indices()[k])] = static_cast<int>(k);
    for (auto& t : pattern) {
        const int i = new_of_old[static_cast<std::size_t>(t.row())];
        const int j = new_of_old[static_cast<std::size_t>(t.col())];
        t = Eigen::Triplet<double>(std::min(i, j), std::max(i, j), 0.0);
    }
    for (auto& p : pos_var) p = new_of_old[static_cast<std::size_t>(p)];
    for (auto& p : pos_eq) p = new_of_old[static_cast<std::size_t>(p)];
}

// Index into kkt's values of the upper-triangle entry at (i, j) or (j, i).
int InteriorPointSolver::Impl::kkt_slot(int i, int j) const {
    const int r = std::min(i, j), c = std::max(i, j);
    const int* begin = kkt.innerIndexPtr() + kkt.outerIndexPtr()[c];
    const int* end = kkt.innerIndexPtr() + kkt.outerIndexPtr()[c + 1];
    return static_cast<int>(std::lower_bound(begin, end, r) - kkt.innerIndexPtr());
}

// Where refresh_values() puts P, A_eq and the regularization, and factor() the variable
// bounds' z/s: found once per structure so that a solve only adds into slots.
void InteriorPointSolver::Impl::locate_matrix_slots(const QpProblem& qp) {
    p_slot.clear();
    for (int j = 0; j < n; ++j)
        for (Eigen::SparseMatrix<double>::InnerIterator it(qp.p, j); it; ++it)
            p_slot.push_back(it.row() <= j ? kkt_slot(var_pos(it.row()), var_pos(j)) : -1);
    aeq_slot.clear();
    for (int e = 0; e < meq; ++e)
        for (RowIterator it(a_rows, eq_row(e)); it; ++it)
            aeq_slot.push_back(kkt_slot(var_pos(it.col()), eq_pos(e)));
    var_diag_slot.resize(static_cast<std::size_t>(n));
    for (int j = 0; j < n; ++j)
        var_diag_slot[static_cast<std::size_t>(j)] = kkt_slot(var_pos(j), var_pos(j));
    eq_diag_slot.resize(static_cast<std::size_t>(meq));
    for (int e = 0; e < meq; ++e)
        eq_diag_slot[static_cast<std::size_t>(e)] = kkt_slot(eq_pos(e), eq_pos(e));
}

// Where each inequality row's outer product a_r' a_r (scaled by the row's z/s in factor())
// goes, upper-triangle entries only, row by row.
void InteriorPointSolver::Impl::locate_product_slots() {
    prod_ptr.assign(1, 0);
    prod_slot.clear();
    for (int r : ineq_rows) {
        for (RowIterator i(a_rows, r); i; ++i)
            for (RowIterator j(a_rows, r); j; ++j)
                if (var_pos(i.col()) <= var_pos(j.col()))
                    prod_slot.push_back(kkt_slot(var_pos(i.col()), var_pos(j.col())));
        prod_ptr.push_back(static_cast<int>(prod_slot.size()));
    }
    prod_coef.resize(prod_slot.size());
}

// Every finite bound of a row or variable as a one-sided constraint (their constants d are
// refreshed per solve).
void InteriorPointSolver::Impl::list_one_sided_constraints() {
    cons.clear();
    for (int r = 0; r < m; ++r) {
        const auto kind = row_kind[static_cast<std::size_t>(r)];
        if (kind & 4) continue;
        if (kind & 1) cons.push_back({r, -1, 1.0, 0.0});
        if (kind & 2) cons.push_back({r, -1, -1.0, 0.0});
    }
    for (int j = 0; j < n; ++j) {
        const auto kind = var_kind[static_cast<std::size_t>(j)];
        // A fixed variable (lower == upper) is two one-sided bounds.
        if (kind & 5) cons.push_back({-1, j, 1.0, 0.0});
        if (kind & 6) cons.push_back({-1, j, -1.0, 0.0});
    }
}

// The symbolic analysis is the costly part of a new structure; one whose KKT pattern equals
// the pattern factored last (in the MPC, a lazy line row added to a stage: its variables are
// those of the stage's other line rows) keeps it.
void InteriorPointSolver::Impl::analyze_if_new_pattern() {
    const auto outer = to_vector(kkt.outerIndexPtr(), kkt.outerSize() + 1);
    const auto inner = to_vector(kkt.innerIndexPtr(), kkt.nonZeros());
    if (outer != kkt_outer || inner != kkt_inner) {
        kkt_outer = outer;
        kkt_inner = inner;
        ldlt.analyzePattern(kkt);
        ++analyses;
    }
}

void InteriorPointSolver::Impl::refresh_values(const QpProblem& qp) {
    a_rows = qp.a;  // same pattern, new values
    kkt_base.assign(static_cast<std::size_t>(kkt.nonZeros()), 0.0);
    for (Eigen::Index k = 0; k < qp.p.nonZeros(); ++k)
        if (p_slot[static_cast<std::size_t>(k)] >= 0)
            kkt_base[static_cast<std::size_t>(p_slot[static_cast<std::size_t>(k)])] +=
                qp.p.valuePtr()[k];
    std::size_t k = 0;
    for (int e = 0; e < meq; ++e)
        for (RowIterator it(a_rows, eq_row(e)); it; ++it)
            kkt_base[static_cast<std::size_t>(aeq_slot[k++])] += it.value();
    for (int j = 0; j < n; ++j)
        kkt_base[static_cast<std::size_t>(var_diag_slot[static_cast<std::size_t>(j)])] +=
            kPrimalRegularization;
    for (int e = 0; e < meq; ++e)
        kkt_base[static_cast<std::size_t>(eq_diag_slot[static_cast<std::size_t>(e)])] -=
            kDualRegularization;
    std::size_t c = 0;
    for (int r : ineq_rows)
        for (RowIterator i(a_rows, r); i; ++i)
            for (RowIterator j(a_rows, r); j; ++j)
                if (var_pos(i.col()) <= var_pos(j.col())) prod_coef[c++] = i.value() * j.value();
    b.resize(meq);
    for (int e = 0; e < meq; ++e) b[e] = qp.l[eq_row(e)];
    for (auto& o : cons) {
        if (o.row >= 0)
            o.d = o.sign > 0 ? qp.l[o.row] : -qp.u[o.row];
        else
            o.d = o.sign > 0 ? qp.x_lower[o.var] : -qp.x_upper[o.var];
    }
}

void InteriorPointSolver::Impl::c_times(const Eigen::VectorXd& ax,
                                        const Eigen::VectorXd& x,
                                        Eigen::VectorXd& c) const {
    c.resize(static_cast<Eigen::Index>(cons.size()));
    for (std::size_t k = 0; k < cons.size(); ++k) {
        const auto& o = cons[k];
        c[static_cast<Eigen::Index>(k)] = o.sign * (o.row >= 0 ? ax[o.row] : x[o.var]);
    }
}

void InteriorPointSolver::Impl::scatter_ct(const Eigen::VectorXd& v, Eigen::VectorXd& out) {
    w_row.setZero(m);
    for (std::size_t k = 0; k < cons.size(); ++k) {
        const auto& o = cons[k];
        if (o.row >= 0)
            w_row[o.row] += o.sign * v[static_cast<Eigen::Index>(k)];
        else
            out[o.var] += o.sign * v[static_cast<Eigen::Index>(k)];
    }
}

bool InteriorPointSolver::Impl::factor(const Eigen::VectorXd& s, const Eigen::VectorXd& z) {
    // A pivot can cancel to exactly zero when z/s spans many orders of magnitude (1e20 -
    // 1e20). Then z/s is capped, lower each attempt: a bound that tight is pinned either way,
    // and the step stays a descent step for the residuals (only less exact for that bound).
    double cap = std::numeric_limits<double>::infinity();
    for (int attempt = 0; attempt < 4; ++attempt) {
        double* values = kkt.valuePtr();
        std::copy(kkt_base.begin(), kkt_base.end(), values);
        d_row.setZero(m);
        d_var.setZero(n);
        for (std::size_t k = 0; k < cons.size(); ++k) {
            const auto& o = cons[k];
            const double dk =
                std::min(z[static_cast<Eigen::Index>(k)] / s[static_cast<Eigen::Index>(k)], cap);
            if (o.row >= 0)
                d_row[o.row] += dk;
            else
                d_var[o.var] += dk;
        }
        for (int j = 0; j < n; ++j) values[var_diag_slot[static_cast<std::size_t>(j)]] += d_var[j];
        for (std::size_t i = 0; i < ineq_rows.size(); ++i) {
            const double dr = d_row[ineq_rows[i]];
            for (int k = prod_ptr[i]; k < prod_ptr[i + 1]; ++k)
                values[prod_slot[static_cast<std::size_t>(k)]] +=
                    dr * prod_coef[static_cast<std::size_t>(k)];
        }
        ldlt.factorize(kkt);
        if (ldlt.info() == Eigen::Success) return true;
        cap = 1e14 / std::pow(100.0, attempt);
    }
    return false;
}

void InteriorPointSolver::Impl::solve_kkt(const Eigen::VectorXd& rhs_in, Eigen::VectorXd& out) {
    out = ldlt.solve(rhs_in);
    // Refine against the unregularized matrix: K0 = K - rho I_var + delta I_eq, until the
    // residual is at rounding level (most solves need one check and no correction; a
    // correction costs as much as the solve).
    const double enough = kRefinementTolerance * std::max(1.0, rhs_in.lpNorm<Eigen::Infinity>());
    for (int it = 0; it <= kRefinementSteps; ++it) {
        res = kkt.selfadjointView<Eigen::Upper>() * out;
        for (int j = 0; j < n; ++j) {
            const int pj = var_pos(j);
            res[pj] -= kPrimalRegularization * out[pj];
        }
        for (int e = 0; e < meq; ++e) {
            const int pe = eq_pos(e);
            res[pe] += kDualRegularization * out[pe];
        }
        res = rhs_in - res;
        if (it == kRefinementSteps || res.lpNorm<Eigen::Infinity>() <= enough) break;
        out += ldlt.solve(res);
    }
}

QpResult InteriorPointSolver::Impl::run(const QpProblem& qp) {
    start = Clock::now();
    QpResult result;
    if (!qp.is_valid()) {
        result.status = QpStatus::kInvalidProblem;
        return result;
    }
    if (!same_structure(qp)) setup(qp);
    refresh_values(qp);
    Iterate it = first_iterate();
    rhs.resize(n + meq);
    // The starting point is solved with the matrix at s = z = 1.
    if (!factor(it.s, it.z)) {
        result.status = QpStatus::kNumericalError;
        return result;
    }
    starting_point(qp, it);
    result.status = iterate_until_stop(qp, it, result);
    result.x = it.x;
    write_multipliers(it, result);
    result.solve_ms = ms_since(start);
    return result;
}

// s = z = 1, x = y = 0, the constants d of the current problem, the work vectors sized.
InteriorPointSolver::Impl::Iterate InteriorPointSolver::Impl::first_iterate() const {
    const auto mc = static_cast<Eigen::Index>(cons.size());
    Iterate it;
    it.x = Eigen::VectorXd::Zero(n);
    it.y = Eigen::VectorXd::Zero(meq);
    it.s = Eigen::VectorXd::Ones(mc);
    it.z = Eigen::VectorXd::Ones(mc);
    it.d.resize(mc);
    for (Eigen::Index k = 0; k < mc; ++k) it.d[k] = cons[static_cast<std::size_t>(k)].d;
    for (Eigen::VectorXd* v : {&it.rd, &it.step.dx, &it.top, &it.wz}) v->resize(n);
    for (Eigen::VectorXd* v : {&it.rp, &it.step.dy}) v->resize(meq);
    for (Eigen::VectorXd* v :
         {&it.rc, &it.rsz, &it.tmp, &it.step.ds, &it.step.dz, &it.affine.ds, &it.affine.dz})
        v->resize(mc);
    return it;
}

// Starting point (as CVXOPT's coneqp): x minimizes 1/2 x'Px + q'x + 1/2 |C x - d|^2
// subject to A_eq x = b; its slack s = C x - d and z = -s satisfy the dual equations;
// both are shifted into the interior by as much as the most negative entry needs.
void InteriorPointSolver::Impl::starting_point(const QpProblem& qp, Iterate& it) {
    it.top = -qp.q;
    ct_times(it.d, it.top);
    for (int j = 0; j < n; ++j) rhs[var_pos(j)] = it.top[j];
    for (int e = 0; e < meq; ++e) rhs[eq_pos(e)] = b[e];
    solve_kkt(rhs, sol);
    for (int j = 0; j < n; ++j) it.x[j] = sol[var_pos(j)];
    it.ax = a_rows * it.x;
    c_times(it.ax, it.x, it.cx);
    it.s = it.cx - it.d;
    it.z = -it.s;
    if (!cons.empty()) {
        const double lift_s = -it.s.minCoeff(), lift_z = -it.z.minCoeff();
        if (lift_s >= 0.0) it.s.array() += 1.0 + lift_s;
        if (lift_z >= 0.0) it.z.array() += 1.0 + lift_z;
    }
}

// Predictor-corrector steps until a stopping test holds; `result` gets the last iterate's
// residuals, objective and iteration count.
QpStatus InteriorPointSolver::Impl::iterate_until_stop(const QpProblem& qp,
                                                       Iterate& it,
                                                       QpResult& result) {
    primal_scale = 1.0 + std::max(inf_norm(b), inf_norm(it.d));
    for (int iter = 0;; ++iter) {
        const Measures at = measure(qp, it);
        result.iterations = iter;
        result.primal_residual = at.primal_residual;
        result.dual_residual = at.dual_residual;
        result.objective = at.objective;
        if (const auto stop = stop_status(at, it, iter)) return *stop;
        if (!factor(it.s, it.z) || !mehrotra_step(it, at)) return QpStatus::kNumericalError;
    }
}

// The residuals at the iterate: rc = C x - s - d, rp = A_eq x - b, rd = P x + q - A_eq' y
// - C' z. Returns |A_eq' y + C' z|_inf, a term of the dual residual's scale.
double InteriorPointSolver::Impl::residuals(const QpProblem& qp, Iterate& it) {
    it.ax = a_rows * it.x;
    it.px = qp.p.selfadjointView<Eigen::Upper>() * it.x;
    c_times(it.ax, it.x, it.cx);
    it.rc = it.cx - it.s - it.d;
    for (int e = 0; e < meq; ++e) it.rp[e] = it.ax[eq_row(e)] - b[e];
    it.rd = it.px + qp.q;
    it.wz.setZero();
    scatter_ct(it.z, it.wz);
    for (int e = 0; e < meq; ++e) w_row[eq_row(e)] += it.y[e];
    it.wz.noalias() += a_rows.transpose() * w_row;
    it.rd -= it.wz;
    return inf_norm(it.wz);
}

InteriorPointSolver::Impl::Measures InteriorPointSolver::Impl::measure(const QpProblem& qp,
                                                                       Iterate& it) {
    const double wz_norm = residuals(qp, it);
    const auto mc = static_cast<Eigen::Index>(cons.size());
    Measures at;
    at.objective = 0.5 * it.x.dot(it.px) + qp.q.dot(it.x) + qp.offset;
    at.primal_residual = std::max(inf_norm(it.rp), inf_norm(it.rc));
    at.dual_residual = inf_norm(it.rd);
    at.gap = mc ? it.s.dot(it.z) : 0.0;
    at.mu = mc ? at.gap / static_cast<double>(mc) : 0.0;
    at.dual_scale = 1.0 + std::max({inf_norm(qp.q), inf_norm(it.px), wz_norm});
    return at;
}

// The tests in the order they are tried: converged (relative to the terms' scales), x
// running off (unbounded below), multipliers growing with the primal residual still open
// (no feasible point), then the caps.
std::optional<QpStatus> InteriorPointSolver::Impl::stop_status(const Measures& at,
                                                               const Iterate& it,
                                                               int iter) const {
    const double tol = settings.tolerance;
    if (at.primal_residual <= tol * primal_scale && at.dual_residual <= tol * at.dual_scale &&
        at.gap <= tol * (1.0 + std::abs(at.objective)))
        return QpStatus::kSolved;
    if (inf_norm(it.x) > kUnboundedPrimal) return QpStatus::kDualInfeasible;
    if (iter > 10 && at.primal_residual > 1e3 * tol * primal_scale &&
        std::max(inf_norm(it.z), inf_norm(it.y)) > kInfeasibleMultiplier * at.dual_scale)
        return QpStatus::kPrimalInfeasible;
    if (iter >= settings.max_iterations) return QpStatus::kMaxIterations;
    if (settings.time_limit_ms > 0.0 && ms_since(start) > settings.time_limit_ms)
        return QpStatus::kTimeLimit;
    return std::nullopt;
}

// One Mehrotra predictor-corrector step on the factored matrix (Nocedal & Wright, section
// 16.6): the affine step sets the centering sigma = (mu_aff / mu)^3, the corrector adds the
// second-order term. False when the step is not finite.
bool InteriorPointSolver::Impl::mehrotra_step(Iterate& it, const Measures& at) {
    const auto mc = static_cast<Eigen::Index>(cons.size());
    it.rsz = -it.s.cwiseProduct(it.z);
    const Step& affine = it.affine;
    newton(it.rsz, it, it.affine);
    double alpha = std::min(max_step(it.s, affine.ds), max_step(it.z, affine.dz));
    double sigma = 0.0;
    if (mc) {
        const double mu_aff =
            (it.s + alpha * affine.ds).dot(it.z + alpha * affine.dz) / static_cast<double>(mc);
        sigma = std::pow(std::clamp(mu_aff / at.mu, 0.0, 1.0), 3);
    }
    it.rsz = -it.s.cwiseProduct(it.z) - affine.ds.cwiseProduct(affine.dz);
    // Never aim below a tenth of the stopping gap: complementarity far below it only
    // spreads z/s over more orders of magnitude and costs the linear solves accuracy
    // the dual residual needs.
    const double mu_floor = 0.1 * settings.tolerance * (1.0 + std::abs(at.objective)) /
                            static_cast<double>(std::max<Eigen::Index>(mc, 1));
    it.rsz.array() += std::max(sigma * at.mu, mu_floor);
    const Step& step = it.step;
    newton(it.rsz, it, it.step);
    alpha =
        std::min(1.0, kStepToBoundary * std::min(max_step(it.s, step.ds), max_step(it.z, step.dz)));
    if (!step.dx.allFinite() || !step.dz.allFinite()) return false;
    it.x += alpha * step.dx;
    it.y += alpha * step.dy;
    it.s += alpha * step.ds;
    it.z += alpha * step.dz;
    return true;
}

// Newton step for the right-hand side r_sz (complementarity) at the current residuals: the
// condensed KKT system's solution, then ds and dz from it.
void InteriorPointSolver::Impl::newton(const Eigen::VectorXd& r_sz, Iterate& it, Step& out) {
    const auto mc = static_cast<Eigen::Index>(cons.size());
    for (Eigen::Index k = 0; k < mc; ++k) it.tmp[k] = (r_sz[k] - it.z[k] * it.rc[k]) / it.s[k];
    it.top = -it.rd;
    ct_times(it.tmp, it.top);
    for (int j = 0; j < n; ++j) rhs[var_pos(j)] = it.top[j];
    for (int e = 0; e < meq; ++e) rhs[eq_pos(e)] = -it.rp[e];
    solve_kkt(rhs, sol);
    out.dx.resize(n);
    out.dy.resize(meq);
    for (int j = 0; j < n; ++j) out.dx[j] = sol[var_pos(j)];
    for (int e = 0; e < meq; ++e) out.dy[e] = -sol[eq_pos(e)];
    it.ax = a_rows * out.dx;
    c_times(it.ax, out.dx, out.ds);
    out.ds += it.rc;
    for (Eigen::Index k = 0; k < mc; ++k) out.dz[k] = (r_sz[k] - it.z[k] * out.ds[k]) / it.s[k];
}

// Row multipliers in the sign convention of l <= A x <= u.
void InteriorPointSolver::Impl::write_multipliers(const Iterate& it, QpResult& result) const {
    result.y = Eigen::VectorXd::Zero(m);
    for (int e = 0; e < meq; ++e) result.y[eq_row(e)] = it.y[e];
    for (std::size_t k = 0; k < cons.size(); ++k)
        if (cons[k].row >= 0)
            result.y[cons[k].row] += cons[k].sign * it.z[static_cast<Eigen::Index>(k)];
}

InteriorPointSolver::InteriorPointSolver(QpSettings settings) : impl_(std::make_unique<Impl>()) {
    impl_->settings = settings;
}
InteriorPointSolver::~InteriorPointSolver() = default;

QpResult InteriorPointSolver::solve(const QpProblem& problem) {
    return impl_->run(problem);
}

int InteriorPointSolver::symbolic_analyses() const {
    return impl_->analyses;
}

}  // namespace packetgrid::control
