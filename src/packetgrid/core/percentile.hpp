// SPDX-License-Identifier: MIT
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace packetgrid::core {

/// The q-quantile (q in [0, 1]) of a sample by the nearest rank below, 0 for an empty one:
/// the latency and lateness figures of the networked runs and the load tests.
inline double percentile(std::vector<double> sample, double q) {
    if (sample.empty()) return 0.0;
    const auto k = static_cast<std::size_t>(q * static_cast<double>(sample.size() - 1));
    std::nth_element(sample.begin(), sample.begin() + static_cast<std::ptrdiff_t>(k), sample.end());
    return sample[k];
}

}  // namespace packetgrid::core
