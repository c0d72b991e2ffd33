// SPDX-License-Identifier: MIT
#include "packetgrid/control/mpc.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"

namespace packetgrid::control {

namespace {

constexpr double kBaseMva = 100.0;  // the QP's per-unit base
constexpr double kInf = std::numeric_limits<double>::infinity();
// A flow counts as violating when it exceeds its rating by more than this (MW): well above
// the QP's tolerance, far below anything that matters to a line.
constexpr double kLineViolationMw = 1e-4;

struct RowBuilder {
    std::vector<Eigen::Triplet<double>> entries;
    std::vector<double> lower, upper;
    std::vector<int> stage;
    int add(double lo, double hi, int t) {
        lower.push_back(lo);
        upper.push_back(hi);
        stage.push_back(t);
        return static_cast<int>(lower.size()) - 1;
    }
    void coef(int row, int col, double v) { entries.emplace_back(row, col, v); }
};

bool finite_state(const MpcVppState& s) {
    return std::isfinite(s.e_mwh) && std::isfinite(s.e_min_mwh) && std::isfinite(s.e_max_mwh) &&
           std::isfinite(s.p_mw) && std::isfinite(s.p_ch_max_mw) && std::isfinite(s.p_dis_max_mw) &&
           std::isfinite(s.ramp_ch_mw_per_s) && std::isfinite(s.ramp_dis_mw_per_s);
}

}  // namespace

bool MpcGenerator::is_valid(core::Refusal* why) const {
    PG_CHECK_OPTION(why, p_min_mw, std::isfinite(p_min_mw) && p_min_mw <= p_max_mw);
    PG_CHECK_OPTION(why, p_max_mw, std::isfinite(p_max_mw));
    PG_CHECK_OPTION(why, ramp_mw_per_min, ramp_mw_per_min >= 0.0 && std::isfinite(ramp_mw_per_min));
    PG_CHECK_OPTION(why, cost_per_mw2, cost_per_mw2 > 0.0 && std::isfinite(cost_per_mw2));
    return true;
}

bool MpcVpp::is_valid(core::Refusal* why) const {
    PG_CHECK_OPTION(why, eta_ch, eta_ch > 0.0 && eta_ch <= 1.0);
    PG_CHECK_OPTION(why, eta_dis, eta_dis > 0.0 && eta_dis <= 1.0);
    PG_CHECK_OPTION(why, rating_mw, rating_mw > 0.0 && std::isfinite(rating_mw));
    PG_CHECK_OPTION(why, buses.size(), !buses.empty());
    return true;
}

MpcNetwork make_mpc_network(const grid::Case& c, int area_number) {
    MpcNetwork net;
    net.ptdf = grid::make_ptdf(c);
    net.dc = grid::make_dc_model(c);
    for (const auto& br : c.branches)
        net.rating_mw.push_back(br.in_service && br.rate_a_mva > 0.0 ? br.rate_a_mva : 0.0);
    bool any = false;
    for (std::size_t b = 0; b < c.buses.size(); ++b) {
        net.bus_in_area.push_back(c.buses[b].area == area_number);
        any |= c.buses[b].area == area_number;
        if (c.buses[b].type == grid::BusType::kRef) net.ref_bus = static_cast<int>(b);
    }
    if (!any)
        throw core::ConfigError(
            fmt::format("{}: mpc area {} has no buses", c.source.string(), area_number));
    return net;
}

struct MpcController::Impl {
    MpcNetwork net;
    std::vector<MpcGenerator> gens;
    std::vector<MpcVpp> vpps;
    MpcOptions options;
    std::unique_ptr<QpSolver> solver, retry;
    int ng = 0, nv = 0, stride = 0, horizon = 0;
    // PTDF columns of the decisions (per branch): generators, and each VPP's injection
    // (discharge-positive), the mean of its buses' columns.
    std::vector<Eigen::VectorXd> phi_gen, phi_vpp;
    std::vector<int> rated;  // branches with a rating
    // (step, line) pairs in the lazy set, as a flag per step and branch.
    std::vector<std::vector<char>> line_set;
    QpProblem qp;

    // Variable layout of one stage.
    int gen(int t, int g) const { return t * stride + g; }
    int vpp(int t, int j, int k) const { return t * stride + ng + 3 * j + k; }
    int bal_pos(int t) const { return t * stride + ng + 3 * nv; }
    int bal_neg(int t) const { return bal_pos(t) + 1; }
    int line_slack(int t) const { return bal_pos(t) + 2; }
    int soc_slack(int t, int j) const { return bal_pos(t) + 3 + j; }
    // The QP's energy unit, MWh: 100 MW for one sample time.
    double e_unit() const { return kBaseMva * options.sample_s / 3600.0; }
    // Slack prices per QP unit (per unit power, or energy unit).
    double balance_price() const { return options.balance_penalty_per_mw * kBaseMva; }
    double line_price() const { return options.line_penalty_per_mw * kBaseMva; }
    double soc_price() const { return options.soc_penalty_per_mwh * e_unit(); }

    // The input after checks: what every formulation uses.
    struct Prepared {
        std::vector<MpcVppState> vpp;
        std::vector<bool> active;
        std::vector<std::string> dropped;
        std::vector<double> gen_prev_mw;
        std::vector<Eigen::VectorXd> inj_mw;        // per step
        std::vector<Eigen::VectorXd> base_flow_mw;  // per step, PTDF * inj
        std::vector<double> area_rhs_mw;            // export - area's fixed injection, per step
    };
    Prepared prepare(const MpcInput& in) const;
    // Rows and objective common to both formulations, for `stage_width` variables per stage
    // of which the first `stride` are the common layout.
    void add_common(const Prepared& p,
                    const MpcInput& in,
                    int stage_width,
                    RowBuilder& rows,
                    std::vector<Eigen::Triplet<double>>& hess,
                    Eigen::VectorXd& q,
                    double& offset,
                    Eigen::VectorXd& lo,
                    Eigen::VectorXd& hi) const;
    void build_ptdf_qp(const Prepared& p, const MpcInput& in);
    MpcPlan extract(const Prepared& p, const Eigen::VectorXd& x) const;
};

MpcController::Impl::Prepared MpcController::Impl::prepare(const MpcInput& in) const {
    Prepared p;
    p.vpp = in.vpps;
    p.active.assign(static_cast<std::size_t>(nv), true);
    for (int j = 0; j < nv; ++j) {
        auto& s = p.vpp[static_cast<std::size_t>(j)];
        std::string why;
        if (!finite_state(s))
            why = "a value of its report is not finite";
        else if (s.p_ch_max_mw < 0.0 || s.p_dis_max_mw < 0.0)
            why = "a negative power limit";
        else if (s.ramp_ch_mw_per_s < 0.0 || s.ramp_dis_mw_per_s < 0.0)
            why = "a negative ramp limit";
        else if (!(s.e_min_mwh <= s.e_max_mwh))
            why = "its energy bounds are inverted";
        if (!why.empty()) {
            p.active[static_cast<std::size_t>(j)] = false;
            p.dropped.push_back(fmt::format("{}: {}", vpps[static_cast<std::size_t>(j)].name, why));
            // Out of the plan: no power, an energy state that cannot bind.
            s = MpcVppState{};
            s.e_min_mwh = -kBaseMva;
            s.e_max_mwh = kBaseMva;
        }
    }
    p.gen_prev_mw.resize(static_cast<std::size_t>(ng));
    for (int g = 0; g < ng; ++g) {
        const auto& gd = gens[static_cast<std::size_t>(g)];
        const double v = g < static_cast<int>(in.gen_p_mw.size())
                             ? in.gen_p_mw[static_cast<std::size_t>(g)]
                             : 0.0;
        // Clamped into its limits so that the first ramp row can always be met.
        p.gen_prev_mw[static_cast<std::size_t>(g)] =
            std::isfinite(v) ? std::clamp(v, gd.p_min_mw, gd.p_max_mw) : gd.p_min_mw;
    }
    const auto nb = net.ptdf.cols();
    for (int t = 0; t < horizon; ++t) {
        const std::size_t src =
            std::min<std::size_t>(static_cast<std::size_t>(t), in.bus_injection_mw.size() - 1);
        p.inj_mw.push_back(in.bus_injection_mw[src]);
        // A flat forecast repeats the same vector: one product serves all its steps.
        if (t > 0 && src == std::min<std::size_t>(static_cast<std::size_t>(t - 1),
                                                  in.bus_injection_mw.size() - 1))
            p.base_flow_mw.push_back(p.base_flow_mw.back());
        else
            p.base_flow_mw.push_back(net.ptdf * in.bus_injection_mw[src]);
        double area = 0.0;
        for (Eigen::Index b = 0; b < nb; ++b)
            if (net.bus_in_area[static_cast<std::size_t>(b)]) area += p.inj_mw.back()[b];
        p.area_rhs_mw.push_back(in.area_export_mw - area);
    }
    return p;
}

void MpcController::Impl::add_common(const Prepared& p,
                                     const MpcInput& in,
                                     int width,
                                     RowBuilder& rows,
                                     std::vector<Eigen::Triplet<double>>& hess,
                                     Eigen::VectorXd& q,
                                     double& offset,
                                     Eigen::VectorXd& lo,
                                     Eigen::VectorXd& hi) const {
    const double e_unit = this->e_unit();
    auto at = [&](int t, int local) { return t * width + local; };
    auto G = [&](int t, int g) { return at(t, gen(0, g)); };  // stage-0 index = offset
    auto V = [&](int t, int j, int k) { return at(t, vpp(0, j, k)); };
    const int bp = bal_pos(0), bn = bal_neg(0), ls = line_slack(0);
    for (int t = 0; t < horizon; ++t) {
        // Eq. (1a): c_G (P_G - P_G^r)^2 in per unit.
        for (int g = 0; g < ng; ++g) {
            const auto& gd = gens[static_cast<std::size_t>(g)];
            const double c = gd.cost_per_mw2 * kBaseMva * kBaseMva;
            const double r = in.gen_schedule_mw[static_cast<std::size_t>(g)] / kBaseMva;
            hess.emplace_back(G(t, g), G(t, g), 2.0 * c);
            q[G(t, g)] = -2.0 * c * r;
            offset += c * r * r;
            lo[G(t, g)] = gd.p_min_mw / kBaseMva;
            hi[G(t, g)] = gd.p_max_mw / kBaseMva;
        }
        for (int j = 0; j < nv; ++j) {
            const auto& s = p.vpp[static_cast<std::size_t>(j)];
            const double eps = options.vpp_regularization * kBaseMva /
                               (vpps[static_cast<std::size_t>(j)].rating_mw / kBaseMva);
            for (int k = 0; k < 2; ++k) {
                hess.emplace_back(V(t, j, k), V(t, j, k), 2.0 * eps);
                q[V(t, j, k)] = options.throughput_cost_per_mw * kBaseMva;
                lo[V(t, j, k)] = 0.0;
            }
            hi[V(t, j, 0)] = s.p_ch_max_mw / kBaseMva;   // Eq. (1g)
            hi[V(t, j, 1)] = s.p_dis_max_mw / kBaseMva;  // Eq. (1h)
            const int sl = at(t, soc_slack(0, j));
            q[sl] = 1.0;
            lo[sl] = 0.0;
        }
        // Slacks are measured in $/h of penalty (price 1), so that their multipliers are of
        // order one like every other's; the rows scale them back by 1 / price.
        q[at(t, bp)] = q[at(t, bn)] = q[at(t, ls)] = 1.0;
        lo[at(t, bp)] = lo[at(t, bn)] = lo[at(t, ls)] = 0.0;

        // Eq. (1b) summed over the area: generation - VPP consumption = export - fixed
        // injection, with the interchange at schedule; the slacks carry what cannot be met.
        const double rhs = p.area_rhs_mw[static_cast<std::size_t>(t)] / kBaseMva;
        const int bal = rows.add(rhs, rhs, t);
        for (int g = 0; g < ng; ++g)
            if (net.bus_in_area[static_cast<std::size_t>(gens[static_cast<std::size_t>(g)].bus)])
                rows.coef(bal, G(t, g), 1.0);
        for (int j = 0; j < nv; ++j) {
            rows.coef(bal, V(t, j, 0), -1.0);
            rows.coef(bal, V(t, j, 1), 1.0);
        }
        rows.coef(bal, at(t, bp), 1.0 / balance_price());
        rows.coef(bal, at(t, bn), -1.0 / balance_price());

        // Eq. (1f): generator ramps, step 0 from the present set-point.
        for (int g = 0; g < ng; ++g) {
            const auto& gd = gens[static_cast<std::size_t>(g)];
            if (gd.ramp_mw_per_min <= 0.0) continue;
            const double step = gd.ramp_mw_per_min * options.sample_s / 60.0 / kBaseMva;
            const double prev =
                t == 0 ? p.gen_prev_mw[static_cast<std::size_t>(g)] / kBaseMva : 0.0;
            const int r = rows.add(prev - step, prev + step, t);
            rows.coef(r, G(t, g), 1.0);
            if (t > 0) rows.coef(r, G(t - 1, g), -1.0);
        }
        for (int j = 0; j < nv; ++j) {
            const auto& s = p.vpp[static_cast<std::size_t>(j)];
            const auto& vd = vpps[static_cast<std::size_t>(j)];
            // Eq. (1i-1j) on the net power P_ch - P_dis, which is what a VPP ramps: up (more
            // consumption) at its charge ramp, down at its discharge ramp. Separate ramps on
            // P_ch and P_dis, as Eq. (1i-1j) write them, would let a plan charge and discharge
            // at once to double its ramp. Step 0 starts from the present power, clamped into
            // the limits so that a limit that just shrank stays feasible.
            const double up = s.ramp_ch_mw_per_s * options.sample_s / kBaseMva;
            const double down = s.ramp_dis_mw_per_s * options.sample_s / kBaseMva;
            const double p0 =
                t == 0 ? std::clamp(s.p_mw, -s.p_dis_max_mw, s.p_ch_max_mw) / kBaseMva : 0.0;
            const int r = rows.add(p0 - down, p0 + up, t);
            rows.coef(r, V(t, j, 0), 1.0);
            rows.coef(r, V(t, j, 1), -1.0);
            if (t > 0) {
                rows.coef(r, V(t - 1, j, 0), -1.0);
                rows.coef(r, V(t - 1, j, 1), 1.0);
            }
            // Eq. (1k): S[l+1] = S[l] + T_s (eta_ch P_ch - P_dis / eta_dis), with S in units
            // of 100 MW x T_s so that every coefficient is of order one.
            const double e0 = t == 0 ? s.e_mwh / e_unit : 0.0;
            const int d = rows.add(e0, e0, t);
            rows.coef(d, V(t, j, 2), 1.0);
            if (t > 0) rows.coef(d, V(t - 1, j, 2), -1.0);
            rows.coef(d, V(t, j, 0), -vd.eta_ch);
            rows.coef(d, V(t, j, 1), 1.0 / vd.eta_dis);
            // Eq. (1l), soft: S_min - sigma <= S <= S_max + sigma.
            const int sl = at(t, soc_slack(0, j));
            const int rl = rows.add(s.e_min_mwh / e_unit, kInf, t);
            rows.coef(rl, V(t, j, 2), 1.0);
            rows.coef(rl, sl, 1.0 / soc_price());
            const int ru = rows.add(-kInf, s.e_max_mwh / e_unit, t);
            rows.coef(ru, V(t, j, 2), 1.0);
            rows.coef(ru, sl, -1.0 / soc_price());
        }
    }
}

void MpcController::Impl::build_ptdf_qp(const Prepared& p, const MpcInput& in) {
    const int n = stride * horizon;
    RowBuilder rows;
    std::vector<Eigen::Triplet<double>> hess;
    qp.q = Eigen::VectorXd::Zero(n);
    qp.offset = 0.0;
    qp.x_lower = Eigen::VectorXd::Constant(n, -kInf);
    qp.x_upper = Eigen::VectorXd::Constant(n, kInf);
    add_common(p, in, stride, rows, hess, qp.q, qp.offset, qp.x_lower, qp.x_upper);
    // Eq. (1c-1d) condensed: -f - sigma <= base + phi' u <= f + sigma for the lazy pairs.
    // Every row names all decisions of its step (explicit zeros included), so the KKT
    // pattern is the same whichever lines are in the set.
    for (int t = 0; t < horizon; ++t)
        for (int l : rated) {
            if (!line_set[static_cast<std::size_t>(t)][static_cast<std::size_t>(l)]) continue;
            const double f = net.rating_mw[static_cast<std::size_t>(l)];
            const double base = p.base_flow_mw[static_cast<std::size_t>(t)][l];
            for (int side = 0; side < 2; ++side) {
                const int r = side == 0 ? rows.add(-kInf, (f - base) / kBaseMva, t)
                                        : rows.add((-f - base) / kBaseMva, kInf, t);
                for (int g = 0; g < ng; ++g)
                    rows.coef(r, gen(t, g), phi_gen[static_cast<std::size_t>(g)][l]);
                for (int j = 0; j < nv; ++j) {
                    const double ph = phi_vpp[static_cast<std::size_t>(j)][l];
                    rows.coef(r, vpp(t, j, 0), -ph);
                    rows.coef(r, vpp(t, j, 1), ph);
                }
                rows.coef(r, line_slack(t), (side == 0 ? -1.0 : 1.0) / line_price());
            }
        }
    const auto m = static_cast<Eigen::Index>(rows.lower.size());
    qp.p.resize(n, n);
    qp.p.setFromTriplets(hess.begin(), hess.end());
    qp.a.resize(m, n);
    qp.a.setFromTriplets(rows.entries.begin(), rows.entries.end());
    qp.l = Eigen::Map<const Eigen::VectorXd>(rows.lower.data(), m);
    qp.u = Eigen::Map<const Eigen::VectorXd>(rows.upper.data(), m);
    qp.row_stage = rows.stage;
    qp.var_stage.resize(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k) qp.var_stage[static_cast<std::size_t>(k)] = k / stride;
}

MpcPlan MpcController::Impl::extract(const Prepared& p, const Eigen::VectorXd& x) const {
    MpcPlan plan;
    plan.dropped = p.dropped;
    plan.vpp_active = p.active;
    for (int t = 0; t < horizon; ++t) {
        std::vector<double> g(static_cast<std::size_t>(ng)), v(static_cast<std::size_t>(nv)), ch(v),
            dis(v), e(v);
        for (int i = 0; i < ng; ++i) g[static_cast<std::size_t>(i)] = x[gen(t, i)] * kBaseMva;
        for (int j = 0; j < nv; ++j) {
            ch[static_cast<std::size_t>(j)] = x[vpp(t, j, 0)] * kBaseMva;
            dis[static_cast<std::size_t>(j)] = x[vpp(t, j, 1)] * kBaseMva;
            e[static_cast<std::size_t>(j)] = x[vpp(t, j, 2)] * e_unit();
            v[static_cast<std::size_t>(j)] =
                ch[static_cast<std::size_t>(j)] - dis[static_cast<std::size_t>(j)];
            plan.soc_slack_mwh =
                std::max(plan.soc_slack_mwh, x[soc_slack(t, j)] / soc_price() * e_unit());
        }
        const double bal = std::max(x[bal_pos(t)], x[bal_neg(t)]) / balance_price();
        plan.balance_slack_mw = std::max(plan.balance_slack_mw, bal * kBaseMva);
        plan.line_slack_mw =
            std::max(plan.line_slack_mw, x[line_slack(t)] / line_price() * kBaseMva);
        plan.gen_p_mw.push_back(std::move(g));
        plan.vpp_p_mw.push_back(std::move(v));
        plan.vpp_ch_mw.push_back(std::move(ch));
        plan.vpp_dis_mw.push_back(std::move(dis));
        plan.vpp_e_mwh.push_back(std::move(e));
    }
    return plan;
}

MpcController::MpcController(MpcNetwork network,
                             std::vector<MpcGenerator> generators,
                             std::vector<MpcVpp> vpps,
                             MpcOptions options)
    : impl_(std::make_unique<Impl>()) {
    core::require_valid(options, "mpc");
    for (const auto& g : generators)
        core::require_valid(g, fmt::format("mpc generator '{}'", g.name).c_str());
    for (const auto& v : vpps) core::require_valid(v, fmt::format("mpc vpp '{}'", v.name).c_str());
    auto& im = *impl_;
    im.net = std::move(network);
    im.gens = std::move(generators);
    im.vpps = std::move(vpps);
    im.options = options;
    im.solver = make_qp_solver(options.backend, options.qp);
    if (options.retry_with_ipopt && options.backend == QpBackend::kInteriorPoint)
        im.retry = make_qp_solver(QpBackend::kIpopt, options.qp);
    im.ng = static_cast<int>(im.gens.size());
    im.nv = static_cast<int>(im.vpps.size());
    im.stride = im.ng + 4 * im.nv + 3;
    im.horizon = options.horizon_steps;
    for (const auto& g : im.gens) im.phi_gen.push_back(im.net.ptdf.col(g.bus));
    for (const auto& v : im.vpps) {
        Eigen::VectorXd phi = Eigen::VectorXd::Zero(im.net.ptdf.rows());
        for (int b : v.buses) phi += im.net.ptdf.col(b);
        im.phi_vpp.push_back(phi / static_cast<double>(v.buses.size()));
    }
    for (std::size_t l = 0; l < im.net.rating_mw.size(); ++l)
        if (im.net.rating_mw[l] > 0.0) im.rated.push_back(static_cast<int>(l));
    im.line_set.assign(static_cast<std::size_t>(im.horizon),
                       std::vector<char>(im.net.rating_mw.size(), options.lazy_lines ? 0 : 1));
}

MpcController::~MpcController() = default;
MpcController::MpcController(MpcController&&) noexcept = default;

MpcPlan MpcController::solve(const MpcInput& input) {
    using clock = std::chrono::steady_clock;
    const auto start = clock::now();
    auto& im = *impl_;
    MpcPlan plan;
    if (input.bus_injection_mw.empty() || input.gen_schedule_mw.size() != im.gens.size() ||
        input.vpps.size() != im.vpps.size() ||
        input.bus_injection_mw.front().size() != im.net.ptdf.cols()) {
        plan.status = QpStatus::kInvalidProblem;
        return plan;
    }
    const auto prepared = im.prepare(input);
    QpResult r;
    int rounds = 0;
    int iterations = 0;
    for (;;) {
        ++rounds;
        im.build_ptdf_qp(prepared, input);
        r = im.solver->solve(im.qp);
        iterations += r.iterations;
        if (r.status != QpStatus::kSolved && im.retry) {
            r = im.retry->solve(im.qp);
            iterations += r.iterations;
            ++plan.retried;
        }
        if (r.status != QpStatus::kSolved) break;
        // Screen every flow of the plan; add the pairs near or over their rating.
        bool violated = false;
        for (int t = 0; t < im.horizon; ++t) {
            const auto& base = prepared.base_flow_mw[static_cast<std::size_t>(t)];
            auto& set = im.line_set[static_cast<std::size_t>(t)];
            for (int l : im.rated) {
                double f = base[l];
                for (int g = 0; g < im.ng; ++g)
                    f += im.phi_gen[static_cast<std::size_t>(g)][l] * r.x[im.gen(t, g)] * kBaseMva;
                for (int j = 0; j < im.nv; ++j)
                    f += im.phi_vpp[static_cast<std::size_t>(j)][l] *
                         (r.x[im.vpp(t, j, 1)] - r.x[im.vpp(t, j, 0)]) * kBaseMva;
                const double rating = im.net.rating_mw[static_cast<std::size_t>(l)];
                if (set[static_cast<std::size_t>(l)] ||
                    std::abs(f) < (1.0 - im.options.lazy_margin) * rating)
                    continue;
                set[static_cast<std::size_t>(l)] = 1;
                violated |= std::abs(f) > rating + kLineViolationMw;
            }
        }
        if (!violated || rounds >= im.options.max_lazy_rounds) break;
    }
    if (r.status == QpStatus::kSolved) {
        const int retried = plan.retried;
        plan = im.extract(prepared, r.x);
        plan.retried = retried;
    } else {
        plan.dropped = prepared.dropped;
        plan.vpp_active = prepared.active;
    }
    plan.status = r.status;
    plan.objective = r.objective;
    plan.lazy_rounds = rounds;
    plan.iterations = iterations;
    for (const auto& s : im.line_set)
        plan.line_rows += static_cast<int>(std::count(s.begin(), s.end(), char{1}));
    // Carry the set to the next solve shifted one step (the last step keeps its own).
    if (im.options.lazy_lines && im.horizon > 1) {
        std::rotate(im.line_set.begin(), im.line_set.begin() + 1, im.line_set.end());
        im.line_set.back() = im.line_set[static_cast<std::size_t>(im.horizon - 2)];
    }
    plan.solve_ms = std::chrono::duration<double, std::milli>(clock::now() - start).count();
    return plan;
}

QpProblem MpcController::b_theta_qp(const MpcInput& input) const {
    const auto& im = *impl_;
    const auto prepared = im.prepare(input);
    const int nb = static_cast<int>(im.net.ptdf.cols());
    // Per stage: the common layout, then the bus angles, then the REF bus's injection.
    const int width = im.stride + nb + 1;
    const int n = width * im.horizon;
    QpProblem b;
    RowBuilder rows;
    std::vector<Eigen::Triplet<double>> hess;
    b.q = Eigen::VectorXd::Zero(n);
    b.x_lower = Eigen::VectorXd::Constant(n, -kInf);
    b.x_upper = Eigen::VectorXd::Constant(n, kInf);
    im.add_common(prepared, input, width, rows, hess, b.q, b.offset, b.x_lower, b.x_upper);
    const auto& bbus = im.net.dc.bbus;
    const auto& bf = im.net.dc.bf;
    const Eigen::SparseMatrix<double, Eigen::RowMajor> bbus_r = bbus, bf_r = bf;
    for (int t = 0; t < im.horizon; ++t) {
        const int o = t * width;
        const int theta0 = o + im.stride, p_ref = o + im.stride + nb;
        b.x_lower[theta0 + im.net.ref_bus] = b.x_upper[theta0 + im.net.ref_bus] = 0.0;
        // Eq. (1b) at every bus: B theta = injections (fixed + dispatched + REF's).
        for (int bus = 0; bus < nb; ++bus) {
            const double rhs = prepared.inj_mw[static_cast<std::size_t>(t)][bus] / kBaseMva;
            const int r = rows.add(rhs, rhs, t);
            for (decltype(bbus_r)::InnerIterator it(bbus_r, bus); it; ++it)
                rows.coef(r, theta0 + static_cast<int>(it.col()), it.value());
            for (int g = 0; g < im.ng; ++g)
                if (im.gens[static_cast<std::size_t>(g)].bus == bus)
                    rows.coef(r, o + im.gen(0, g), -1.0);
            for (int j = 0; j < im.nv; ++j) {
                const auto& buses = im.vpps[static_cast<std::size_t>(j)].buses;
                const double share = 1.0 / static_cast<double>(buses.size());
                for (int vb : buses)
                    if (vb == bus) {
                        rows.coef(r, o + im.vpp(0, j, 0), share);   // charging withdraws
                        rows.coef(r, o + im.vpp(0, j, 1), -share);  // discharging injects
                    }
            }
            if (bus == im.net.ref_bus) rows.coef(r, p_ref, -1.0);
        }
        // Eq. (1c-1d): every rated line, with the step's line slack.
        for (int l : im.rated) {
            const double f = im.net.rating_mw[static_cast<std::size_t>(l)] / kBaseMva;
            for (int side = 0; side < 2; ++side) {
                const int r = side == 0 ? rows.add(-kInf, f, t) : rows.add(-f, kInf, t);
                for (decltype(bf_r)::InnerIterator it(bf_r, l); it; ++it)
                    rows.coef(r, theta0 + static_cast<int>(it.col()), it.value());
                rows.coef(r, o + im.line_slack(0), (side == 0 ? -1.0 : 1.0) / im.line_price());
            }
        }
    }
    const auto m = static_cast<Eigen::Index>(rows.lower.size());
    b.p.resize(n, n);
    b.p.setFromTriplets(hess.begin(), hess.end());
    b.a.resize(m, n);
    b.a.setFromTriplets(rows.entries.begin(), rows.entries.end());
    b.l = Eigen::Map<const Eigen::VectorXd>(rows.lower.data(), m);
    b.u = Eigen::Map<const Eigen::VectorXd>(rows.upper.data(), m);
    return b;
}

const QpProblem& MpcController::last_qp() const {
    return impl_->qp;
}
const MpcOptions& MpcController::options() const {
    return impl_->options;
}
const std::vector<MpcGenerator>& MpcController::generators() const {
    return impl_->gens;
}
const std::vector<MpcVpp>& MpcController::vpps() const {
    return impl_->vpps;
}
int MpcController::gen_var(int t, int g) const {
    return impl_->gen(t, g);
}
int MpcController::vpp_var(int t, int j, int k) const {
    return impl_->vpp(t, j, k);
}

}  // namespace packetgrid::control
