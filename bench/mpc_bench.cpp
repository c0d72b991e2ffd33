// SPDX-License-Identifier: MIT
// MPC solve time on the synthetic 161-bus system over a receding-horizon run
// (docs/design.md, "Performance targets": M = 60 median <= 2 ms, max <= 10 ms, >= 15x faster
// than Ipopt on the same QP).
//
// One benchmark iteration is a closed loop like paper-mpc's 75 solves: a 50 MW load drop in
// the internal area is metered from solve 4 on, the 45 MWh battery and the PEM VPP start half
// full, and each solve's first step becomes the next solve's state (set-points, energies,
// powers). The grid's dynamics are left out, so the QPs are the controller's alone. Counters:
// median_ms and max_ms per solve over every iteration's solves, rounds_max (lazy rounds),
// iterations_mean (interior-point iterations per solve, all rounds).
//
//   build/bin/mpc_bench --benchmark_filter='M:60'

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>

#include "packetgrid/control/mpc.hpp"
#include "packetgrid/grid/matpower_reader.hpp"

namespace {

namespace pg = packetgrid;

struct Loop {
    pg::grid::Case c;
    pg::control::MpcNetwork net;
    std::vector<pg::control::MpcGenerator> gens;
    std::vector<pg::control::MpcVpp> vpps;
    Eigen::VectorXd injection, after_step;  // metered net injection per bus, MW
    std::vector<double> schedule;
    double export_mw = 0.0;
};

Loop make_loop() {
    Loop s;
    s.c = pg::grid::read_matpower(PACKETGRID_SOURCE_DIR "/data/cases/synth161.m");
    const auto n = static_cast<Eigen::Index>(s.c.buses.size());
    s.injection = Eigen::VectorXd::Zero(n);
    for (Eigen::Index b = 0; b < n; ++b)
        s.injection[b] = -s.c.buses[static_cast<std::size_t>(b)].pd_mw;
    for (std::size_t g = 0; g < s.c.generators.size(); ++g) {
        const auto& gen = s.c.generators[g];
        const int row = s.c.bus_index(gen.bus);
        if (gen.is_renewable()) {
            s.injection[row] += gen.pg_mw;
        } else if (gen.name == "g1" || gen.name == "g2") {
            s.gens.push_back({gen.name, row, gen.pmin_mw, gen.pmax_mw, gen.ramp_agc_mw_per_min,
                              s.c.gencost[g].coefficients[0]});
            s.schedule.push_back(gen.pg_mw);
        }
    }
    s.net = pg::control::make_mpc_network(s.c, 1);
    double area_load = 0.0;
    for (std::size_t b = 0; b < s.c.buses.size(); ++b)
        if (s.net.bus_in_area[b]) {
            s.export_mw += s.injection[static_cast<Eigen::Index>(b)];
            area_load += s.c.buses[b].pd_mw;
        }
    for (double p : s.schedule) s.export_mw += p;
    s.after_step = s.injection;
    for (std::size_t b = 0; b < s.c.buses.size(); ++b)
        if (s.net.bus_in_area[b])
            s.after_step[static_cast<Eigen::Index>(b)] += 50.0 * s.c.buses[b].pd_mw / area_load;
    pg::control::MpcVpp battery{"battery", {s.c.bus_index(124)}, 0.95, 0.95, 50.0};
    pg::control::MpcVpp pem{"pem", {}, 1.0, 1.0, 5.0};
    for (int bus : {6, 17, 39, 51, 55, 58, 88, 105, 127, 129})
        pem.buses.push_back(s.c.bus_index(bus));
    s.vpps = {battery, pem};
    return s;
}

// Args: horizon M, backend (0 ours, 1 Ipopt), lazy lines (1) or every line (0).
void BM_MpcRecedingHorizon161(benchmark::State& state) {
    static const Loop s = make_loop();
    pg::control::MpcOptions o;
    o.horizon_steps = static_cast<int>(state.range(0));
    o.backend =
        state.range(1) ? pg::control::QpBackend::kIpopt : pg::control::QpBackend::kInteriorPoint;
    o.lazy_lines = state.range(2) != 0;
    pg::control::MpcController mpc(s.net, s.gens, s.vpps, o);
    std::vector<double> ms;
    int failed = 0, rounds = 0;
    double iterations = 0.0;
    for (auto _ : state) {
        pg::control::MpcInput in;
        in.gen_p_mw = s.schedule;
        in.gen_schedule_mw = s.schedule;
        in.area_export_mw = s.export_mw;
        pg::control::MpcVppState bat{22.5, 0.0, 45.0, 0.0, 50.0, 50.0, 5.0, 5.0};
        pg::control::MpcVppState fleet{15.0, 0.0, 30.0, 0.0, 4.5, 4.5, 0.05, 0.05};
        in.vpps = {bat, fleet};
        for (int k = 0; k < 75; ++k) {
            in.bus_injection_mw = {k >= 4 ? s.after_step : s.injection};
            const auto t0 = std::chrono::steady_clock::now();
            const auto plan = mpc.solve(in);
            ms.push_back(
                std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                    .count());
            rounds = std::max(rounds, plan.lazy_rounds);
            iterations += plan.iterations;
            if (!plan.ok()) {
                ++failed;
                continue;
            }
            in.gen_p_mw = plan.gen_p_mw[0];
            for (std::size_t j = 0; j < in.vpps.size(); ++j) {
                in.vpps[j].e_mwh = plan.vpp_e_mwh[0][j];
                in.vpps[j].p_mw = plan.vpp_p_mw[0][j];
            }
        }
    }
    std::sort(ms.begin(), ms.end());
    state.counters["median_ms"] = ms[ms.size() / 2];
    state.counters["max_ms"] = ms.back();
    state.counters["failed"] = failed;
    state.counters["rounds_max"] = rounds;
    state.counters["iterations_mean"] = iterations / static_cast<double>(ms.size());
    state.SetItemsProcessed(static_cast<std::int64_t>(ms.size()));
}
BENCHMARK(BM_MpcRecedingHorizon161)
    ->ArgNames({"M", "ipopt", "lazy"})
    ->Args({30, 0, 1})
    ->Args({30, 1, 1})
    ->Args({60, 0, 1})
    ->Args({60, 1, 1})
    ->Args({60, 0, 0})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
