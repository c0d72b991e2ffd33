// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <cstdint>

namespace packetgrid::core {

/// Philox4x32-10 (Salmon et al., "Parallel random numbers: as easy as 1, 2, 3", SC 2011):
/// a counter-based generator, a keyed bijection of a 128-bit counter. Checked against the
/// Random123 known-answer vectors in tests/core. Inline: the coordinator keys every request
/// with one block, and a loop of inlined blocks overlaps their ten dependent rounds.
inline std::array<std::uint32_t, 4> philox4x32_10(std::array<std::uint32_t, 4> c,
                                                  std::array<std::uint32_t, 2> k) {
    constexpr std::uint32_t kM0 = 0xD2511F53u, kM1 = 0xCD9E8D57u;
    constexpr std::uint32_t kW0 = 0x9E3779B9u;  // golden ratio
    constexpr std::uint32_t kW1 = 0xBB67AE85u;  // sqrt(3) - 1
    for (int round = 0; round < 10; ++round) {
        const std::uint64_t p0 = static_cast<std::uint64_t>(kM0) * c[0];
        const std::uint64_t p1 = static_cast<std::uint64_t>(kM1) * c[2];
        c = {static_cast<std::uint32_t>(p1 >> 32) ^ c[1] ^ k[0], static_cast<std::uint32_t>(p1),
             static_cast<std::uint32_t>(p0 >> 32) ^ c[3] ^ k[1], static_cast<std::uint32_t>(p0)};
        k[0] += kW0;
        k[1] += kW1;
    }
    return c;
}

/// What a draw is for. Part of the counter, so the draws of one entity at one step for
/// different purposes never overlap, whatever order the code asks for them in.
enum class RngPurpose : std::uint16_t {
    kInitialState = 1,
    kRequest = 2,
    kHotWaterDraw = 3,
    kCoordinator = 4,  // retired (the coordinator draws priority keys, kPriority): kept so
                       // that no later purpose reuses the number and repeats old streams
    kReference = 5,
    kSyntheticCase = 6,
    kPriority = 7,
    kEvSession = 8,  // keyed by (charger, day)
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
    /// 64 uniform random bits.
    std::uint64_t bits64();

  private:
    std::uint32_t next_u32();

    std::array<std::uint32_t, 2> key_;
    std::array<std::uint32_t, 4> counter_;
    std::array<std::uint32_t, 4> block_{};
    int used_ = 4;
    bool has_spare_normal_ = false;
    double spare_normal_ = 0.0;
};

/// The first 64 bits of the streams of many entities at one step: head.bits64(entity) is
/// RandomStream(seed, entity, step, purpose).bits64() without building the stream, the seed
/// mixed once (for one draw per entity, as the coordinator's priority keys).
class StreamHead {
  public:
    StreamHead(std::uint64_t seed, std::uint64_t step, RngPurpose purpose);
    std::uint64_t bits64(std::uint32_t entity) const {
        const auto b = philox4x32_10({0u, entity, step_lo_, step_hi_purpose_}, key_);
        return (static_cast<std::uint64_t>(b[0]) << 32) | b[1];
    }

  private:
    std::array<std::uint32_t, 2> key_;
    std::uint32_t step_lo_, step_hi_purpose_;
};

}  // namespace packetgrid::core
