// SPDX-License-Identifier: MIT
#pragma once

// The terms a device contributes to its fleet's step sums, and the sums themselves. The
// in-process fleet sums its devices' terms; the VPP server (one process, or shards and an
// aggregator) sums the same terms from the devices' status reports (docs/protocol.md, "How
// the server decides"; docs/scale-out.md). Each term is rounded once to an integer in fixed
// units and the sums are 64-bit integers: integer addition is associative, so any order of
// devices, blocks, threads, shards or message arrival gives the same bits.

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace packetgrid::pem {

/// One device's terms of one step's sums, in W and J (its record, Fleet::record_devices;
/// what it reports to the server). Each field gets at most one term per device per step.
struct StepTerms {
    double p_w = 0, p_base_w = 0, e_j = 0, p_on_w = 0, p_max_w = 0, p_min_w = 0;
    double ramp_up_w_per_s = 0, ramp_down_w_per_s = 0;
    double grid_in_j = 0, standby_j = 0, draw_j = 0, conversion_j = 0;
    std::int64_t devices_on = 0, opted_out = 0, optout_events = 0, expiries = 0;
    std::int64_t qos_violations = 0, draw_excursions = 0;
};

/// Fixed units of the sums: powers (and ramps) in uW, energies in mJ. A term rounds to
/// them with a relative error below 1e-10 for any device of 10 W and 10 kJ or more. The
/// largest term any source admits (a 10 MW device, a 10 GJ store: the wire protocol's and
/// the fleet's bounds) is 1e13 units, below the 2^51 that to_fixed() needs. The fleet
/// refuses a fleet whose sums could leave int64 (FleetOptions::is_valid); sums of reports
/// wrap modulo 2^64 rather than overflow (still order-free), which only a hub with more than
/// 10^5 devices reporting 10 MW each could reach.
inline constexpr std::int64_t kFixedUnitsPerW = 1000000;
inline constexpr std::int64_t kFixedUnitsPerJ = 1000;
inline constexpr double kFixedPerW = static_cast<double>(kFixedUnitsPerW);
inline constexpr double kFixedPerJ = static_cast<double>(kFixedUnitsPerJ);

/// x rounded to the nearest integer (ties to even), for |x| < 2^51. Adding 1.5 * 2^52 puts
/// x where doubles are spaced 1 apart, so the addition itself rounds; it is branch-free and
/// inlines, unlike std::llrint (a library call on x86-64). Needs IEEE round-to-nearest and
/// no -ffast-math (which would fold the addition away).
inline std::int64_t to_fixed(double x) {
    constexpr double kShift = 6755399441055744.0;  // 1.5 * 2^52
    return std::bit_cast<std::int64_t>(x + kShift) - std::bit_cast<std::int64_t>(kShift);
}

/// sum + x modulo 2^64: two's-complement addition without signed overflow. Modulo 2^64 it
/// is still associative and commutative, so a hostile report can make a sum wrong but
/// never undefined or order-dependent.
inline std::int64_t wrapping_add(std::int64_t sum, std::int64_t x) {
    return static_cast<std::int64_t>(static_cast<std::uint64_t>(sum) +
                                     static_cast<std::uint64_t>(x));
}

/// A sum of real terms held as an integer count of 1/kUnitsPerSi of the SI unit: each term
/// is rounded once as it is added (to_fixed), and sums add as integers. The fleet's loops
/// write `sums.p_w += x` alike into a StepTerms (doubles) and a StepSums (these).
// (An integer template argument: clang 14, the sanitizer build's compiler, has no
// floating-point ones.)
template <std::int64_t kUnitsPerSi>
struct Fixed {
    static constexpr double kScale = static_cast<double>(kUnitsPerSi);
    std::int64_t units = 0;
    void operator+=(double x) { units = wrapping_add(units, to_fixed(x * kScale)); }
    // -x * k is -(x * k) exactly and the rounding is symmetric, so a term subtracted here
    // and one added as -x to a StepTerms round to the same integer.
    void operator-=(double x) { units = wrapping_add(units, to_fixed(-x * kScale)); }
    void operator+=(Fixed other) { units = wrapping_add(units, other.units); }
    /// The sum in millions of the SI unit (MW), and an energy in MWh; one correctly rounded
    /// division each.
    double mega() const { return static_cast<double>(units) / (kScale * 1e6); }
    double mwh() const { return static_cast<double>(units) / (kScale * 3.6e9); }
    bool operator==(const Fixed&) const = default;
};
using FixedPower = Fixed<kFixedUnitsPerW>;   ///< W, as an integer count of uW
using FixedEnergy = Fixed<kFixedUnitsPerJ>;  ///< J, as an integer count of mJ

/// One step's sums over devices: the fields of StepTerms, the real ones in fixed units.
struct StepSums {
    FixedPower p_w, p_base_w;
    FixedEnergy e_j;
    FixedPower p_on_w, p_max_w, p_min_w;
    FixedPower ramp_up_w_per_s, ramp_down_w_per_s;
    FixedEnergy grid_in_j, standby_j, draw_j, conversion_j;
    std::int64_t devices_on = 0, opted_out = 0, optout_events = 0, expiries = 0;
    std::int64_t qos_violations = 0, draw_excursions = 0;
    /// Adds one device's terms, each rounded to the fixed units.
    void add(const StepTerms& device);
    /// Adds sums made elsewhere (a block, a shard).
    void add(const StepSums& other);
    bool operator==(const StepSums&) const = default;
};

/// Devices per block of the fleet's parallel step (a unit of work; the sums no longer
/// depend on it).
inline constexpr std::int64_t kFleetBlockDevices = 4096;

struct FleetStepStats;
/// The fleet's step statistics from its sums (every field but requests and
/// e_capacity_mwh, which are not sums of the step).
void set_stats_from_sums(const StepSums& total, FleetStepStats* stats);

}  // namespace packetgrid::pem
