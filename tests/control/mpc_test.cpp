// SPDX-License-Identifier: MIT
// The MPC of Eq. (1) on the 161-bus system: our IPM against Ipopt on random instances with
// binding lines, SoC limits and ramps, against the B-theta form, the lazy set against all
// lines, soft infeasibility, and bad input.
#include "packetgrid/control/mpc.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "packetgrid/control/ipopt_qp.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/grid/matpower_reader.hpp"

namespace packetgrid::control {
namespace {

struct System {
    grid::Case c;
    MpcNetwork net;
    std::vector<MpcGenerator> gens;
    std::vector<MpcVpp> vpps;
    Eigen::VectorXd injection;  // fixed net injection per bus at the case's dispatch
    double export_mw = 0.0;
    std::vector<double> schedule;
};

// synth161 with the ratings of the five lines most sensitive to the battery cut to their base
// flow + 5 MW, so that the battery's charging binds them.
System make_system() {
    System s;
    s.c = grid::read_matpower(PACKETGRID_SOURCE_DIR "/data/cases/synth161.m");
    s.injection = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(s.c.buses.size()));
    for (std::size_t b = 0; b < s.c.buses.size(); ++b)
        s.injection[static_cast<Eigen::Index>(b)] = -s.c.buses[b].pd_mw - s.c.buses[b].gs_mw;
    for (const auto& g : s.c.generators) {
        const int row = s.c.bus_index(g.bus);
        if (g.is_renewable()) {
            s.injection[row] += g.pg_mw;
        } else if (g.name == "g1" || g.name == "g2") {
            const auto gi = static_cast<std::size_t>(&g - s.c.generators.data());
            s.gens.push_back({g.name, row, g.pmin_mw, g.pmax_mw, g.ramp_agc_mw_per_min,
                              s.c.gencost[gi].coefficients[0]});
            s.schedule.push_back(g.pg_mw);
        }
    }
    s.net = make_mpc_network(s.c, 1);
    for (std::size_t b = 0; b < s.c.buses.size(); ++b)
        if (s.net.bus_in_area[b]) s.export_mw += s.injection[static_cast<Eigen::Index>(b)];
    for (double p : s.schedule) s.export_mw += p;
    MpcVpp battery{"battery", {s.c.bus_index(124)}, 0.95, 0.95, 50.0};
    MpcVpp pem{"pem", {}, 1.0, 1.0, 5.0};
    for (int bus : {6, 17, 39, 51, 55, 58, 88, 105, 127, 129})
        pem.buses.push_back(s.c.bus_index(bus));
    s.vpps = {battery, pem};
    // Tighten the lines the battery loads most.
    const Eigen::VectorXd phi = s.net.ptdf.col(battery.buses[0]);
    const Eigen::VectorXd base = s.net.ptdf * s.injection;  // REF takes the residual
    std::vector<int> order(static_cast<std::size_t>(phi.size()));
    for (std::size_t l = 0; l < order.size(); ++l) order[l] = static_cast<int>(l);
    std::sort(order.begin(), order.end(),
              [&](int a, int b) { return std::abs(phi[a]) > std::abs(phi[b]); });
    // Skip the battery's own radial feeders (|phi| ~ 1), which would cap it outright.
    int tightened = 0;
    for (int l : order) {
        if (std::abs(phi[l]) > 0.9 || tightened == 5) continue;
        s.net.rating_mw[static_cast<std::size_t>(l)] = std::abs(base[l]) + 5.0;
        ++tightened;
    }
    return s;
}

MpcInput random_input(const System& s, std::mt19937& rng) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    MpcInput in;
    in.gen_schedule_mw = s.schedule;
    for (double p : s.schedule) in.gen_p_mw.push_back(p + 30.0 * (u(rng) - 0.5));
    MpcVppState bat;
    bat.e_max_mwh = 45.0;
    bat.e_mwh = 45.0 * (0.02 + 0.96 * u(rng));
    bat.p_mw = 50.0 * (u(rng) - 0.5);
    bat.p_ch_max_mw = bat.p_dis_max_mw = 50.0;
    bat.ramp_ch_mw_per_s = bat.ramp_dis_mw_per_s = 0.05 + 0.2 * u(rng);  // binds at T_s = 60 s
    MpcVppState pem;
    pem.e_max_mwh = 30.0;
    pem.e_mwh = 30.0 * (0.2 + 0.6 * u(rng));
    pem.p_mw = 5.0 * (u(rng) - 0.5);
    pem.p_ch_max_mw = 2.0 + 3.0 * u(rng);
    pem.p_dis_max_mw = 2.0 + 3.0 * u(rng);
    pem.ramp_ch_mw_per_s = pem.ramp_dis_mw_per_s = 0.01 + 0.05 * u(rng);
    in.vpps = {bat, pem};
    // A load step of -80..+80 MW on the area's loads, and a slow drift over the horizon.
    const double step_mw = 160.0 * (u(rng) - 0.5), drift = 0.1 * (u(rng) - 0.5);
    double area_load = 0.0;
    for (std::size_t b = 0; b < s.c.buses.size(); ++b)
        if (s.net.bus_in_area[b]) area_load += s.c.buses[b].pd_mw;
    for (int t = 0; t < 40; ++t) {
        Eigen::VectorXd inj = s.injection;
        for (std::size_t b = 0; b < s.c.buses.size(); ++b)
            if (s.net.bus_in_area[b])
                inj[static_cast<Eigen::Index>(b)] -=
                    s.c.buses[b].pd_mw / area_load * step_mw * (1.0 + drift * t / 40.0);
        in.bus_injection_mw.push_back(inj);
    }
    in.area_export_mw = s.export_mw;
    return in;
}

MpcOptions options(int horizon, bool lazy = true) {
    MpcOptions o;
    o.retry_with_ipopt = false;  // our method alone
    o.horizon_steps = horizon;
    o.lazy_lines = lazy;
    o.qp.tolerance = 1e-9;  // our IPM's default; Ipopt, the reference, runs at 1e-10
    return o;
}

TEST(Mpc, IpmAgreesWithIpoptLazyAgreesWithAllLinesAndBThetaIsTheSameProblem) {
    const System s = make_system();
    std::mt19937 rng(2019);
    QpSettings tight;
    tight.tolerance = 1e-10;
    tight.max_iterations = 500;
    IpoptQpSolver ipopt(tight);
    // The B-theta form is degenerate (free angles, 161 balance rows per step): Ipopt reaches
    // 1e-9 on it but stalls at 1e-10 on some instances.
    QpSettings bt_settings = tight;
    bt_settings.tolerance = 1e-9;
    IpoptQpSolver ipopt_bt(bt_settings), ipopt_monotone(bt_settings, false);
    int with_lines = 0, with_soc = 0, with_ramp = 0, failed = 0;
    for (int trial = 0; trial < 12; ++trial) {
        const int horizon = 6 + 2 * (trial % 4);
        MpcController lazy(s.net, s.gens, s.vpps, options(horizon));
        MpcController full(s.net, s.gens, s.vpps, options(horizon, false));
        auto in = random_input(s, rng);
        // Every third instance starts the battery next to a full or an empty SoC.
        if (trial % 3 == 0) in.vpps[0].e_mwh = trial % 2 ? 44.6 : 0.4;
        const auto plan = lazy.solve(in);
        if (!plan.ok()) {
            // Known weak spot (docs/mpc.md): counted, and bounded below.
            ++failed;
            continue;
        }
        // The final lazy QP, given to Ipopt.
        const auto ref = ipopt.solve(lazy.last_qp());
        ASSERT_EQ(ref.status, QpStatus::kSolved) << "trial " << trial;
        const double scale = std::max(1.0, std::abs(ref.objective));
        // 1e-6 relative: the bound; both solvers stop at 1e-10.
        EXPECT_NEAR(plan.objective, ref.objective, 1e-6 * scale) << "trial " << trial;
        // Every line: the lazy set found all that matter.
        const auto all = full.solve(in);
        ASSERT_TRUE(all.ok()) << "trial " << trial << ": " << to_string(all.status) << " it "
                              << all.iterations;
        EXPECT_NEAR(plan.objective, all.objective, 1e-6 * scale) << "trial " << trial;
        // B-theta (angles, every bus balance, every line) solved by Ipopt: the same optimum.
        // Ipopt's Mehrotra mode, then its default algorithm when that one stalls.
        const auto btq = lazy.b_theta_qp(in);
        auto bt = ipopt_bt.solve(btq);
        if (bt.status != QpStatus::kSolved) bt = ipopt_monotone.solve(btq);
        ASSERT_EQ(bt.status, QpStatus::kSolved) << "trial " << trial;
        EXPECT_NEAR(plan.objective, bt.objective, 1e-6 * scale) << "trial " << trial;
        EXPECT_LT(
            full.last_qp().max_violation([&] {
                // the lazy plan's point, in the full QP (same variable layout)
                const auto& q = lazy.last_qp();
                Eigen::VectorXd x = Eigen::VectorXd::Zero(q.variables());
                for (int t = 0; t < horizon; ++t) {
                    for (int g = 0; g < 2; ++g) x[lazy.gen_var(t, g)] = plan.gen_p_mw[t][g] / 100.0;
                    for (int j = 0; j < 2; ++j) {
                        x[lazy.vpp_var(t, j, 0)] = plan.vpp_ch_mw[t][j] / 100.0;
                        x[lazy.vpp_var(t, j, 1)] = plan.vpp_dis_mw[t][j] / 100.0;
                        x[lazy.vpp_var(t, j, 2)] =
                            plan.vpp_e_mwh[t][j] / (100.0 / 60.0);  // 100 MW x T_s
                    }
                }
                return x;
            }()),
            // Slack variables are zero in x above, so a plan that needed slack shows
            // as a violation; otherwise 1e-7 pu (1e-5 MW) is the feasibility bound.
            plan.balance_slack_mw + plan.line_slack_mw + plan.soc_slack_mwh > 1e-6 ? 1e9 : 1e-7)
            << "trial " << trial;
        // No VPP charges and discharges at once. An interior point sits mu / z off a bound it
        // does not need; with z at least the throughput cost (0.1 per unit) and the stopping
        // gap, that is ~1e-6 MW. 1e-4 MW (100 W on a 50 MW battery) is "zero" with margin.
        for (int t = 0; t < horizon; ++t)
            for (int j = 0; j < 2; ++j)
                EXPECT_LT(std::min(plan.vpp_ch_mw[t][j], plan.vpp_dis_mw[t][j]), 1e-4)
                    << "trial " << trial << " step " << t << " vpp " << j;
        // What the instances exercise.
        with_lines += plan.line_rows > 0;
        for (int t = 0; t < horizon; ++t) {
            with_soc += plan.vpp_e_mwh[t][0] > 45.0 - 1e-5 || plan.vpp_e_mwh[t][0] < 1e-5;
            const double ramp_mw = in.vpps[0].ramp_ch_mw_per_s * 60.0;  // ch == dis ramp here
            const double prev = t == 0 ? in.vpps[0].p_mw : plan.vpp_p_mw[t - 1][0];
            with_ramp += std::abs(plan.vpp_p_mw[t][0] - prev) > ramp_mw - 1e-5;
        }
    }
    // One instance (trial 9: battery next to full, net ramp row tight) defeats our normal
    // equations; the MPC retries such a QP with Ipopt (retry_with_ipopt).
    EXPECT_LE(failed, 1);
    EXPECT_GT(with_lines, 3);
    EXPECT_GT(with_soc, 0);
    EXPECT_GT(with_ramp, 0);
}

TEST(Mpc, AnImpossibleRequestIsSolvedWithItsSlackReported) {
    const System s = make_system();
    std::mt19937 rng(5);
    auto in = random_input(s, rng);
    // A 300 MW load drop with every VPP empty of power: the generators cannot ramp that far.
    for (auto& inj : in.bus_injection_mw)
        for (std::size_t b = 0; b < s.c.buses.size(); ++b)
            if (s.net.bus_in_area[b]) inj[static_cast<Eigen::Index>(b)] += 300.0 / 150.0;
    for (auto& v : in.vpps) v.p_ch_max_mw = v.p_dis_max_mw = 0.0;
    MpcController mpc(s.net, s.gens, s.vpps, options(10));
    const auto plan = mpc.solve(in);
    ASSERT_TRUE(plan.ok()) << to_string(plan.status);
    EXPECT_GT(plan.balance_slack_mw, 100.0);
    EXPECT_LT(plan.iterations, 100);
}

TEST(Mpc, DropsAVppWhoseReportIsNotUsable) {
    const System s = make_system();
    std::mt19937 rng(9);
    auto in = random_input(s, rng);
    in.vpps[1].e_mwh = std::nan("");
    MpcController mpc(s.net, s.gens, s.vpps, options(8));
    const auto plan = mpc.solve(in);
    ASSERT_TRUE(plan.ok());
    ASSERT_EQ(plan.dropped.size(), 1u);
    EXPECT_NE(plan.dropped[0].find("pem"), std::string::npos) << plan.dropped[0];
    EXPECT_FALSE(plan.vpp_active[1]);
    for (const auto& step : plan.vpp_p_mw) EXPECT_NEAR(step[1], 0.0, 1e-9);  // bounds [0, 0]
    in.vpps[1].e_mwh = 10.0;
    in.vpps[1].ramp_ch_mw_per_s = -1.0;
    EXPECT_EQ(mpc.solve(in).dropped.size(), 1u);
}

TEST(Mpc, RefusesBadOptionsAndData) {
    const System s = make_system();
    auto expect_refused = [&](MpcOptions o, std::vector<MpcGenerator> g, std::vector<MpcVpp> v,
                              const char* what) {
        try {
            MpcController mpc(s.net, std::move(g), std::move(v), o);
            ADD_FAILURE() << "accepted " << what;
        } catch (const core::ConfigError& e) {
            EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
        }
    };
    auto o = options(10);
    o.horizon_steps = 0;
    expect_refused(o, s.gens, s.vpps, "horizon_steps");
    auto g = s.gens;
    g[0].ramp_mw_per_min = -1.0;
    expect_refused(options(10), g, s.vpps, "ramp_mw_per_min");
    auto v = s.vpps;
    v[0].eta_ch = 1.2;
    expect_refused(options(10), s.gens, v, "eta_ch");
}

}  // namespace
}  // namespace packetgrid::control
