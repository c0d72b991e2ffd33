// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <cstdint>

namespace packetgrid::core {

/// Philox4x32-10 (Salmon et al., "Parallel random numbers: as easy as 1, 2, 3", SC 2011):
/// a counter-based generator, a keyed bijection of a 128-bit counter. Checked against the
/// Random123 known-answer vectors in tests/core.
std::array<std::uint32_t, 4> philox4x32_10(std::array<std::uint32_t, 4> counter,
                                           std::array<std::uint32_t, 2> key);

/// What a draw is for. Part of the counter, so the draws of one entity at one step for
/// different purposes never overlap, whatever order the code asks for them in.
enum class RngPurpose : std::uint16_t {
    kInitialState = 1,
    kRequest = 2,
    kHotWaterDraw = 3,
    kCoordinator = 4,
    kReference = 5,
    kSyntheticCase = 6,
    kTest = 100,
};

/// A reproducible random stream: a pure function of (seed, entity id, step, purpose).
///
/// This is the only source of randomness in packetgrid. A device's draws depend on nothing
/// but its own identity and the step, so results do not depend on thread count, shard
/// count, or whether the device runs in-process or inside a networked emulator. The
/// distributions are our own (no `std::*_distribution`, whose algorithms differ between
/// standard libraries).
class RandomStream {
  public:
    RandomStream(std::uint64_t seed, std::uint32_t entity, std::uint64_t step, RngPurpose purpose);

    /// Uniform on the open interval (0, 1), 53 random bits.
    double uniform();
    /// Uniform on [lo, hi).
    double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
    /// Exponential with rate 1 (mean 1).
    double exponential();
    /// Standard normal (Box-Muller; the second value is kept for the next call).
    double normal();
    double normal(double mean, double sd) { return mean + sd * normal(); }
    /// Log-normal with the given median and log-standard-deviation.
    double lognormal(double median, double sigma);
    /// Poisson with mean `lambda` >= 0: inversion below 12, Hoermann's PTRS above.
    std::int64_t poisson(double lambda);
    /// Uniform integer in [0, n), n > 0 (Lemire's multiply-shift with rejection).
    std::uint32_t below(std::uint32_t n);

  private:
    std::uint32_t next_u32();

    std::array<std::uint32_t, 2> key_;
    std::array<std::uint32_t, 4> counter_;
    std::array<std::uint32_t, 4> block_{};
    int used_ = 4;
    bool has_spare_normal_ = false;
    double spare_normal_ = 0.0;
};

}  // namespace packetgrid::core
