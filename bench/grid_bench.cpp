// SPDX-License-Identifier: MIT
// One 10 ms RK4 step of the synthetic 161-bus system's dynamics (docs/design.md, "Performance
// targets":
// <= 5 us), with a VPP injection changed every step (the worst case: the battery ramping).

#include <benchmark/benchmark.h>

#include "packetgrid/grid/dynamics.hpp"
#include "packetgrid/grid/matpower_reader.hpp"

namespace {

void BM_GridStep161(benchmark::State& state) {
    namespace pg = packetgrid::grid;
    const pg::Case c = pg::read_matpower(PACKETGRID_SOURCE_DIR "/data/cases/synth161.m");
    std::vector<pg::MachineSpec> machines;
    for (std::size_t g = 0; g < c.generators.size(); ++g)
        if (!c.generators[g].is_renewable()) machines.push_back({static_cast<int>(g), {}});
    pg::GridDynamics grid(c, machines, {});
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
}
BENCHMARK(BM_GridStep161);

}  // namespace

BENCHMARK_MAIN();
