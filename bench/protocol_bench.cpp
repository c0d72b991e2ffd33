// SPDX-License-Identifier: MIT
// The device protocol's hot path in the sharded VPP's capacity run (docs/benchmarks.md, "The
// sharded VPP, a million devices"): encoding a batch frame of statuses (the emulator, one per
// device each step) and parsing it (the shard). Statuses carry values like a water heater's.

#include <benchmark/benchmark.h>

#include <random>

#include "packetgrid/net/protocol.hpp"

namespace {

using namespace packetgrid::net;

std::vector<DeviceMessage> statuses(std::size_t n) {
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<DeviceMessage> v;
    for (std::size_t i = 0; i < n; ++i) {
        Status s;
        s.device = static_cast<std::uint32_t>(100000 + i);
        s.seq = 1765000000000000 + i;
        s.step = 1234;
        s.mode = i % 3 == 0 ? DeviceMode::kCharging : DeviceMode::kIdle;
        s.on = i % 3 == 0;
        s.z = 2.0 * u(rng) - 1.0;
        s.p_w = s.on ? 4500.0 : 0.0;
        s.p_base_w = 120.0 * u(rng);
        s.e_j = 3.0e7 * u(rng);
        s.e_cap_j = 3.1e7;
        s.p_max_w = 4500.0;
        s.ramp_up_w_per_s = 4500.0 * u(rng) / 90.0;
        s.ramp_down_w_per_s = 4500.0 * u(rng) / 90.0;
        v.emplace_back(std::in_place_type<Status>, s);
    }
    return v;
}

constexpr std::size_t kFrame = 2000;  // the emulator's items per frame

void BM_EncodeStatusFrame(benchmark::State& state) {
    const auto v = statuses(kFrame);
    for (auto _ : state) {
        const std::string f = encode_device_frame(v, true);
        benchmark::DoNotOptimize(f.data());
    }
    state.counters["statuses_per_s"] = benchmark::Counter(
        static_cast<double>(kFrame * state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_EncodeStatusFrame);

void BM_ParseStatusFrame(benchmark::State& state) {
    const std::string f = encode_device_frame(statuses(kFrame), true);
    for (auto _ : state) {
        const ParsedFrame p = parse_device_frame(f, kFrame);
        benchmark::DoNotOptimize(p.items.data());
    }
    state.counters["statuses_per_s"] = benchmark::Counter(
        static_cast<double>(kFrame * state.iterations()), benchmark::Counter::kIsRate);
    state.counters["bytes_per_status"] = static_cast<double>(f.size()) / kFrame;
}
BENCHMARK(BM_ParseStatusFrame);

}  // namespace

BENCHMARK_MAIN();
