// SPDX-License-Identifier: MIT
// The phasor solver's speed (docs/benchmarks.md): one 10 ms step of the synthetic 161-bus
// system in AC (target <= 50 us, so that the 75-minute paper run spends under 30 s in the
// grid), and 10 s of the NPCC 140-bus, 48-machine case at 1/120 s (target: 50x faster than
// real time on one core). The NPCC benchmark reads ../shared/cases (PACKETGRID_SHARED_CASES
// or beside the source tree) and is skipped without it.

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>

#include "packetgrid/grid/matpower_reader.hpp"
#include "packetgrid/grid/psse_raw_reader.hpp"
#include "packetgrid/phasor/ac_grid_dynamics.hpp"
#include "packetgrid/phasor/transient_simulation.hpp"

namespace {

namespace pg = packetgrid;

std::filesystem::path shared_cases() {
    if (const char* env = std::getenv("PACKETGRID_SHARED_CASES")) return env;
    for (auto d = std::filesystem::path(PACKETGRID_SOURCE_DIR); !d.empty() && d != d.root_path();
         d = d.parent_path())
        if (std::filesystem::exists(d / "shared/cases/andes")) return d / "shared/cases";
    return {};
}

// The engine's AC grid on synth161 with the battery VPP ramping every step (the paper's
// worst case: its injection changes at every grid step), after the 50 MW load drop.
void BM_AcGridStep161(benchmark::State& state) {
    const pg::grid::Case c =
        pg::grid::read_matpower(PACKETGRID_SOURCE_DIR "/data/cases/synth161.m");
    std::vector<pg::grid::MachineSpec> machines;
    for (std::size_t g = 0; g < c.generators.size(); ++g)
        if (!c.generators[g].is_renewable()) machines.push_back({static_cast<int>(g), {}});
    pg::phasor::AcGridDynamics grid(c, machines, {}, std::nullopt,
                                    pg::phasor::parse_load_model("zip:0,0,1,1,0,0", "loads"));
    const int battery = grid.add_injection({124});
    grid.initialize();
    grid.step_load({10, 20, 30}, -50.0);
    double p = 0.0;
    for (auto _ : state) {
        p = p < 45.0 ? p + 0.05 : 0.0;
        grid.set_injection_mw(battery, -p);
        grid.step();
        benchmark::DoNotOptimize(grid.f_coi_hz());
    }
    state.SetItemsProcessed(state.iterations());
    const auto& st = grid.simulation().stats();
    state.counters["newton_per_step"] =
        static_cast<double>(st.newton_iterations) / static_cast<double>(st.steps);
    state.counters["refreshes_per_step"] =
        static_cast<double>(st.jacobian_refreshes) / static_cast<double>(st.steps);
}
BENCHMARK(BM_AcGridStep161)->Unit(benchmark::kMicrosecond);

// A PSS/E case for `seconds` at `step_s` with a fault at 1 s cleared at 1.1 s, per iteration.
void run_case(
    benchmark::State& state, const char* raw, const char* dyr, double step_s, double seconds) {
    const auto dir = shared_cases();
    if (dir.empty()) {
        state.SkipWithError("../shared/cases not found");
        return;
    }
    const auto p = pg::grid::read_psse_raw(dir / raw);
    const auto models = pg::phasor::bind_dynamic_models(p.c, pg::phasor::read_dyr(dir / dyr));
    pg::phasor::TransientOptions o;
    o.step_s = step_s;
    for (auto _ : state) {
        pg::phasor::TransientSimulation sim(p.c, models, o);
        pg::phasor::Event on;
        on.kind = pg::phasor::Event::Kind::kFaultOn;
        on.t_s = 1.0;
        on.bus = 1;
        on.x_pu = 0.05;
        pg::phasor::Event off = on;
        off.kind = pg::phasor::Event::Kind::kFaultOff;
        off.t_s = 1.1;
        sim.add_event(on);
        sim.add_event(off);
        sim.advance_to(seconds);
        benchmark::DoNotOptimize(sim.omega_pu(0));
    }
    state.counters["real_time_factor"] = benchmark::Counter(
        seconds * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_Npcc10s(benchmark::State& state) {
    run_case(state, "andes/npcc.raw", "andes/npcc_full.dyr", 1.0 / 120.0, 10.0);
}
BENCHMARK(BM_Npcc10s)->Unit(benchmark::kMillisecond);

void BM_Kundur10s(benchmark::State& state) {
    run_case(state, "andes/kundur.raw", "andes/kundur_full.dyr", 1.0 / 30.0, 10.0);
}
BENCHMARK(BM_Kundur10s)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
