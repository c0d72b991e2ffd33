// SPDX-License-Identifier: MIT
#include "interruptible.hpp"

#include <chrono>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>

namespace py = pybind11;

namespace packetgrid::python {

void run_interruptibly(const std::function<void(const std::atomic<bool>& stop)>& work,
                       const std::function<bool()>& stop_requested) {
    std::atomic<bool> stop{false};
    std::mutex m;
    std::condition_variable cv;
    bool done = false;
    std::exception_ptr failure;
    std::optional<py::error_already_set> signal;
    {
        py::gil_scoped_release no_gil;
        std::thread worker([&] {
            try {
                work(stop);
            } catch (...) {
                failure = std::current_exception();
            }
            std::lock_guard lock(m);
            done = true;
            cv.notify_one();
        });
        std::unique_lock lock(m);
        while (!cv.wait_for(lock, std::chrono::milliseconds(50), [&] { return done; })) {
            if (stop_requested && stop_requested()) stop = true;
            if (signal) continue;
            lock.unlock();
            {
                py::gil_scoped_acquire gil;
                if (PyErr_CheckSignals() != 0) {
                    signal.emplace();
                    stop = true;
                }
            }
            lock.lock();
        }
        lock.unlock();
        worker.join();
    }
    if (signal) throw std::move(*signal);
    if (failure) std::rethrow_exception(failure);
}

}  // namespace packetgrid::python
