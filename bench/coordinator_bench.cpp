// SPDX-License-Identifier: MIT
// Coordinator decisions per second in-process (docs/design.md, "Performance targets": >= 20 M
// requests/s). A batch is the requests of one decision period; the target sits in the middle of
// what the batch can reach, so about half are granted.

#include <benchmark/benchmark.h>

#include "packetgrid/pem/coordinator.hpp"

namespace {

using namespace packetgrid;

void BM_CoordinatorDecide(benchmark::State& state) {
    const auto n = static_cast<std::uint32_t>(state.range(0));
    std::vector<pem::PacketRequest> req;
    for (std::uint32_t i = 0; i < n; ++i) req.push_back({i * 3, i % 10 == 0 ? -5.0f : 4.5f});
    std::vector<std::uint8_t> granted(n);
    pem::CoordinatorOptions o;
    o.rule = static_cast<pem::CoordinatorRule>(state.range(1));
    pem::Coordinator c(o, 1, 90, 2.0);
    std::uint64_t step = 0;
    for (auto _ : state) {
        const auto r = c.decide({step++, 100.0, 100.0 + n * 2e-3}, req, granted);
        benchmark::DoNotOptimize(r.grants);
    }
    state.counters["requests_per_s"] =
        benchmark::Counter(double(n) * double(state.iterations()), benchmark::Counter::kIsRate);
}
// Args: batch size, rule (0 threshold, 1 closest, 2 predictive).
BENCHMARK(BM_CoordinatorDecide)
    ->Args({1000, 2})
    ->Args({10000, 2})
    ->Args({100000, 2})
    ->Args({10000, 0})
    ->Args({10000, 1});

}  // namespace

BENCHMARK_MAIN();
