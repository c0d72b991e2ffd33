// SPDX-License-Identifier: MIT
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace packetgrid::core {

/// A small fixed-size pool for data-parallel loops over independent tasks.
///
/// Determinism is the caller's contract: a task's result must depend only on its index (the
/// fleet splits devices into fixed-size blocks and reduces block results in block order),
/// so which thread runs which task never shows in the output.
class ThreadPool {
  public:
    /// `threads` = total threads including the caller; 0 means the hardware concurrency.
    explicit ThreadPool(unsigned threads = 0);
    ~ThreadPool();
    ThreadPool(const ThreadPool&) = delete;
    ThreadPool& operator=(const ThreadPool&) = delete;

    unsigned size() const { return static_cast<unsigned>(workers_.size()) + 1; }

    /// Runs task(i) for i in [0, n) and returns when all are done. The calling thread takes
    /// part. Not reentrant: a task must not call parallel_for on the same pool.
    void parallel_for(std::size_t n, const std::function<void(std::size_t)>& task);

  private:
    void worker_loop();
    void drain();

    std::vector<std::thread> workers_;
    std::mutex mutex_;
    std::condition_variable wake_;
    std::condition_variable done_;
    const std::function<void(std::size_t)>* task_ = nullptr;
    std::size_t task_count_ = 0;
    std::atomic<std::size_t> next_{0};
    std::size_t busy_ = 0;
    std::uint64_t generation_ = 0;
    bool stop_ = false;
};

}  // namespace packetgrid::core
