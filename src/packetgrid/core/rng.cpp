// SPDX-License-Identifier: MIT
#include "packetgrid/core/rng.hpp"

#include <cmath>
#include <numbers>

namespace packetgrid::core {

namespace {

// SplitMix64 finalizer: spreads a user seed (often small: 1, 42) over all key bits.
inline std::uint64_t mix64(std::uint64_t z) {
    z += 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

// Counter words: [0] draw index within a stream, [1] entity, [2] step (low 32 bits), [3]
// step (high 16 bits) and purpose. Steps up to 2^48 (9 years at 1 us) are distinct.
inline std::uint32_t step_hi_purpose(std::uint64_t step, RngPurpose purpose) {
    return static_cast<std::uint32_t>((step >> 32) & 0xFFFFu) |
           (static_cast<std::uint32_t>(purpose) << 16);
}

inline std::array<std::uint32_t, 2> philox_key(std::uint64_t seed) {
    const std::uint64_t key = mix64(seed);
    return {static_cast<std::uint32_t>(key), static_cast<std::uint32_t>(key >> 32)};
}

}  // namespace

RandomStream::RandomStream(std::uint64_t seed,
                           std::uint32_t entity,
                           std::uint64_t step,
                           RngPurpose purpose)
    : key_(philox_key(seed)),
      counter_{0u, entity, static_cast<std::uint32_t>(step), step_hi_purpose(step, purpose)} {}

StreamHead::StreamHead(std::uint64_t seed, std::uint64_t step, RngPurpose purpose)
    : key_(philox_key(seed)),
      step_lo_(static_cast<std::uint32_t>(step)),
      step_hi_purpose_(step_hi_purpose(step, purpose)) {}

std::uint32_t RandomStream::next_u32() {
    if (used_ == 4) {
        block_ = philox4x32_10(counter_, key_);
        ++counter_[0];
        used_ = 0;
    }
    return block_[used_++];
}

double RandomStream::uniform() {
    const std::uint64_t hi = next_u32();
    const std::uint64_t lo = next_u32();
    const std::uint64_t bits53 = ((hi << 32) | lo) >> 11;
    return (static_cast<double>(bits53) + 0.5) * 0x1.0p-53;  // never 0, never 1
}

std::uint64_t RandomStream::bits64() {
    const std::uint64_t hi = next_u32();
    return (hi << 32) | next_u32();
}

double RandomStream::exponential() {
    return -std::log(uniform());
}

double RandomStream::normal() {
    if (has_spare_normal_) {
        has_spare_normal_ = false;
        return spare_normal_;
    }
    const double r = std::sqrt(-2.0 * std::log(uniform()));
    const double theta = 2.0 * std::numbers::pi * uniform();
    spare_normal_ = r * std::sin(theta);
    has_spare_normal_ = true;
    return r * std::cos(theta);
}

double RandomStream::lognormal(double median, double sigma) {
    return median * std::exp(sigma * normal());
}

std::uint32_t RandomStream::below(std::uint32_t n) {
    std::uint64_t m = static_cast<std::uint64_t>(next_u32()) * n;
    auto low = static_cast<std::uint32_t>(m);
    if (low < n) {
        const std::uint32_t threshold = (0u - n) % n;
        while (low < threshold) {
            m = static_cast<std::uint64_t>(next_u32()) * n;
            low = static_cast<std::uint32_t>(m);
        }
    }
    return static_cast<std::uint32_t>(m >> 32);
}

std::int64_t RandomStream::poisson(double lambda) {
    if (!(lambda > 0.0)) return 0;
    if (lambda < 12.0) {
        // Inversion by sequential search: exact, about lambda + 1 iterations.
        double p = std::exp(-lambda);
        double cdf = p;
        const double u = uniform();
        std::int64_t k = 0;
        while (u > cdf && k < 1000) {
            ++k;
            p *= lambda / static_cast<double>(k);
            cdf += p;
        }
        return k;
    }
    // PTRS: W. Hoermann, "The transformed rejection method for generating Poisson random
    // variables", Insurance: Mathematics and Economics 12 (1993).
    const double slam = std::sqrt(lambda);
    const double loglam = std::log(lambda);
    const double b = 0.931 + 2.53 * slam;
    const double a = -0.059 + 0.02483 * b;
    const double inv_alpha = 1.1239 + 1.1328 / (b - 3.4);
    const double v_r = 0.9277 - 3.6224 / (b - 2.0);
    for (;;) {
        const double u = uniform() - 0.5;
        const double v = uniform();
        const double us = 0.5 - std::abs(u);
        const double k = std::floor((2.0 * a / us + b) * u + lambda + 0.43);
        if (us >= 0.07 && v <= v_r) return static_cast<std::int64_t>(k);
        if (k < 0.0 || (us < 0.013 && v > us)) continue;
        if (std::log(v) + std::log(inv_alpha) - std::log(a / (us * us) + b) <=
            -lambda + k * loglam - std::lgamma(k + 1.0)) {
            return static_cast<std::int64_t>(k);
        }
    }
}

}  // namespace packetgrid::core
