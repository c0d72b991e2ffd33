// SPDX-License-Identifier: MIT
// Fleet step throughput at one million devices (docs/design.md, "Performance targets": >= 150 M
// device-steps/s on 2 cores). Each iteration is one device step of the whole fleet under the
// predictive coordinator tracking its baseline, grants included.

#include <benchmark/benchmark.h>

#include "packetgrid/pem/fleet_vpp.hpp"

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

void BM_FleetStep(benchmark::State& state) {
    const auto threads = static_cast<unsigned>(state.range(0));
    core::ThreadPool pool(threads);
    pem::FleetVpp vpp(million(950000, 50000), 1, &pool);
    vpp.burn_in();  // 15 min: packets, draws and opt-outs in their usual mix
    double p_ref = 0.0;
    for (auto _ : state) {
        benchmark::DoNotOptimize(vpp.step(p_ref).p_total_mw);
    }
    state.counters["device_steps_per_s"] = benchmark::Counter(
        static_cast<double>(vpp.fleet().size()) * static_cast<double>(state.iterations()),
        benchmark::Counter::kIsRate);
}
BENCHMARK(BM_FleetStep)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(3.0);

}  // namespace

BENCHMARK_MAIN();
