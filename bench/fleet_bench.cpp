// SPDX-License-Identifier: MIT
// Fleet step throughput at one million devices (docs/design.md, "Performance targets": >= 150 M
// device-steps/s on 2 cores). Each iteration is one device step of the whole fleet under the
// predictive coordinator tracking its baseline, grants included.

#include <benchmark/benchmark.h>

#include "packetgrid/pem/fleet_vpp.hpp"
#include "packetgrid/sim/engine.hpp"

namespace {

using namespace packetgrid;

pem::FleetVppOptions million(std::int64_t heaters, std::int64_t batteries) {
    pem::FleetVppOptions o;
    pem::WaterHeaterOptions w;
    w.count = heaters;
    o.fleet.water_heaters.push_back(w);
    if (batteries > 0) {
        pem::BatteryOptions b;
        b.count = batteries;
        o.fleet.batteries.push_back(b);
    }
    o.fleet.burn_in_h = 0.25;
    return o;
}

// Steps a fleet tracking its baseline, after its burn-in (15 min: packets, draws and
// opt-outs in their usual mix), on range(0) threads.
void run_fleet_steps(benchmark::State& state,
                     const pem::FleetVppOptions& options,
                     std::uint64_t seed = 1) {
    core::ThreadPool pool(static_cast<unsigned>(state.range(0)));
    pem::FleetVpp vpp(options, seed, &pool);
    vpp.burn_in();
    for (auto _ : state) {
        benchmark::DoNotOptimize(vpp.step(0.0).p_total_mw);
    }
    state.counters["device_steps_per_s"] = benchmark::Counter(
        static_cast<double>(vpp.fleet().size()) * static_cast<double>(state.iterations()),
        benchmark::Counter::kIsRate);
}

void BM_FleetStep(benchmark::State& state) {
    run_fleet_steps(state, million(950000, 50000));
}
BENCHMARK(BM_FleetStep)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(3.0);

// The same million split as scenarios/fleet-mixed.toml splits its fleet: 50 % water heaters,
// 4 % batteries, 25 % heat pumps, 21 % EV chargers (starting at 17:00, as cars arrive).
pem::FleetVppOptions mixed_million() {
    pem::FleetVppOptions o = million(500000, 40000);
    pem::HeatPumpOptions h;
    h.count = 250000;
    h.power_kw = 4.5;
    h.min_on_s = h.min_off_s = 60.0;
    o.fleet.heat_pumps.push_back(h);
    pem::EvChargerOptions e;
    e.count = 210000;
    o.fleet.ev_chargers.push_back(e);
    o.fleet.start_hour = 17.0;
    return o;
}

void BM_MixedFleetStep(benchmark::State& state) {
    run_fleet_steps(state, mixed_million());
}
BENCHMARK(BM_MixedFleetStep)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(3.0);

// The fleet of the Python front's overhead figure (bench/python_bench.py steps the same one
// through packetgrid.Fleet): 9,500 water heaters and 500 batteries, one hour of device steps
// after the burn-in, with the seed packetgrid.Fleet(spec, seed=1) gives it (VPP 0 of a
// scenario of seed 1), so both sides do the same work.
void BM_FleetVppStep10k(benchmark::State& state) {
    run_fleet_steps(state, million(9500, 500), sim::vpp_seed(1, 0));
}
BENCHMARK(BM_FleetVppStep10k)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMicrosecond)
    ->UseRealTime()
    ->Iterations(1800);

}  // namespace

BENCHMARK_MAIN();
