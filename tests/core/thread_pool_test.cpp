// SPDX-License-Identifier: MIT
#include "packetgrid/core/thread_pool.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <vector>

namespace packetgrid::core {
namespace {

TEST(ThreadPool, RunsEveryTaskExactlyOnce) {
    for (unsigned threads : {1u, 2u, 4u}) {
        ThreadPool pool(threads);
        for (int round = 0; round < 50; ++round) {
            std::vector<std::atomic<int>> hits(1000);
            pool.parallel_for(hits.size(), [&](std::size_t i) { hits[i].fetch_add(1); });
            for (const auto& h : hits) ASSERT_EQ(h.load(), 1);
        }
    }
}

}  // namespace
}  // namespace packetgrid::core
