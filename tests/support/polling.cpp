// SPDX-License-Identifier: MIT
#include "polling.hpp"

#include <chrono>
#include <thread>

namespace packetgrid::testing {

bool eventually(const std::function<bool()>& ready, double deadline_s, int every_ms) {
    using clock = std::chrono::steady_clock;
    const auto deadline = clock::now() + std::chrono::duration<double>(deadline_s);
    for (;;) {
        if (ready()) return true;
        if (clock::now() > deadline) return ready();
        // The poll's period, not a wait for something to happen.
        std::this_thread::sleep_for(std::chrono::milliseconds(every_ms));
    }
}

}  // namespace packetgrid::testing
