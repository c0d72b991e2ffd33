// SPDX-License-Identifier: MIT
#pragma once

// The coordinator's decision as a cutoff in priority order (docs/pem.md, "Coordinator
// rules"; docs/scale-out.md, "The grant cutoff").
//
// Each request of a step gets a priority key, a counter-based draw of (seed, device, step).
// A step's grants are the requests of one direction in key order up to the point where the
// rule stops granting. Every rule is a prefix in that order: with S_k the power of the
// first k requests (uW, integers), the threshold rule grants while S_k <= gap, the
// closest-to-reference rule while S_(k-1) + S_k < 2 gap, the caps while k <= max grants and
// S_k <= max power, all monotone in k. So the decision is one position in key order, found
// from integer totals, and it does not depend on how the requests are split or ordered:
//
//   round 1: each holder of requests (a shard, or the one in-process coordinator) adds its
//            requests into per-bucket totals (BucketTotals); the totals are summed;
//            find_cutoff_bucket() finds the bucket the cutoff falls in;
//   round 2: the holders send that bucket's requests; resolve_cutoff() finds the exact
//            position; every holder grants its requests before it (GrantCutoff::grants).

#include <cstdint>
#include <span>
#include <vector>

#include "packetgrid/core/rng.hpp"

namespace packetgrid::pem {

/// The priority keys of one step: a request's key is a function of (seed, device, step)
/// only (64 bits of its counter-based stream), computed by whoever holds the request, never
/// taken from a device, which could choose it.
class PriorityKeys {
  public:
    PriorityKeys(std::uint64_t seed, std::uint64_t step)
        : head_(seed, step, core::RngPurpose::kPriority) {}
    std::uint64_t operator()(std::uint32_t device) const { return head_.bits64(device); }

  private:
    core::StreamHead head_;
};

/// Buckets of the key range for round 1: a key's bucket is its top kPriorityBucketBits.
inline constexpr int kPriorityBucketBits = 10;
inline constexpr int kPriorityBuckets = 1 << kPriorityBucketBits;
inline int priority_bucket(std::uint64_t key) {
    return static_cast<int>(key >> (64 - kPriorityBucketBits));
}

/// Requests in key order, ties (never seen with 64-bit keys, but possible) by device.
struct KeyedRequest {
    std::uint64_t key = 0;
    std::uint32_t device = 0;
    std::int64_t power_uw = 0;  ///< signed change in fleet power if granted, uW
    bool charge() const { return power_uw > 0; }
    bool operator<(const KeyedRequest& o) const {
        return key != o.key ? key < o.key : device < o.device;
    }
};

/// A request's power in the cutoff's fixed unit (uW), as every holder rounds it.
std::int64_t request_power_uw(float power_kw);

/// Round 1: per direction and bucket, the number of requests and their power (uW,
/// magnitude).
struct BucketTotals {
    std::vector<std::int64_t> count, power_uw;  // [direction * kPriorityBuckets + bucket]
    BucketTotals();
    void clear();
    void add(const KeyedRequest& request);
    void add(const BucketTotals& other);
    bool operator==(const BucketTotals&) const = default;
};

/// Which requests a rule grants, in fixed units. Built by the coordinator from its estimate
/// and target (make_cutoff_rule); the same object drives both rounds.
struct CutoffRule {
    enum class Kind : std::uint8_t {
        kNone,       ///< grant nothing (on target, or a cap of zero)
        kThreshold,  ///< S_k <= limit_uw
        kClosest,    ///< S_(k-1) + S_k < limit_uw (twice the gap)
        kAll,        ///< grant every request of both directions (burn-in)
    };
    Kind kind = Kind::kNone;
    bool charge = true;  ///< the direction granted: charge (gap > 0) or discharge
    std::int64_t limit_uw = 0;
    std::int64_t max_grants = INT64_MAX;
    std::int64_t max_power_uw = INT64_MAX;
    /// Whether the k-th request (1-based) in key order is granted, given the power of the
    /// first k - 1 and of the first k (magnitudes, uW).
    bool admits(std::int64_t k, std::int64_t before_uw, std::int64_t after_uw) const;
};

/// The rule of one decision: `gap_mw` = target - estimate; `closest` for the
/// closest-to-reference rules, else the threshold rule; `max_grants` and `max_power_mw`
/// the caps (0 and infinity for none); `grant_all` the burn-in.
CutoffRule make_cutoff_rule(
    bool closest, double gap_mw, std::int64_t max_grants, double max_power_mw, bool grant_all);

/// Where the grants stop: requests of the rule's direction strictly before (key, device)
/// in key order are granted (all of them when `everything`, both directions when the rule
/// is kAll).
struct GrantCutoff {
    CutoffRule::Kind kind = CutoffRule::Kind::kNone;
    bool charge = true;
    bool everything = false;
    std::uint64_t key = 0;
    std::uint32_t device = 0;
    bool grants(const KeyedRequest& r) const;
};

/// Round 1 at the aggregator: either the decision already (`done`), or the bucket the
/// cutoff falls in with the count and power of the requests of the direction before it.
struct CutoffSearch {
    bool done = false;
    GrantCutoff cutoff;  ///< when done
    int bucket = 0;
    std::int64_t count_before = 0, power_before_uw = 0;
};
CutoffSearch find_cutoff_bucket(const CutoffRule& rule, const BucketTotals& totals);

/// Round 2: the exact cutoff from every request of the rule's direction in the search's
/// bucket (any order: they are sorted here).
GrantCutoff resolve_cutoff(const CutoffRule& rule,
                           const CutoffSearch& search,
                           std::vector<KeyedRequest> bucket_requests);

/// What a cutoff grants, from the totals of round 1 and the entries of round 2 alone (an
/// aggregator never sees the other requests): the grants, per direction, and their signed
/// power (uW, + charge).
struct GrantedTotals {
    std::int64_t charge_grants = 0, discharge_grants = 0;
    std::int64_t power_uw = 0, abs_power_uw = 0;
    std::int64_t grants() const { return charge_grants + discharge_grants; }
};
GrantedTotals granted_totals(const BucketTotals& totals,
                             const CutoffSearch& search,
                             const GrantCutoff& cutoff,
                             std::span<const KeyedRequest> bucket_entries);

/// A holder's requests of the search's bucket and direction (round 2's message).
std::vector<KeyedRequest> bucket_requests(std::span<const KeyedRequest> requests,
                                          const CutoffRule& rule,
                                          const CutoffSearch& search);

}  // namespace packetgrid::pem
