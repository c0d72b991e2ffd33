// SPDX-License-Identifier: MIT
#include "packetgrid/pem/grant_cutoff.hpp"

#include <algorithm>
#include <cmath>

#include "packetgrid/pem/step_sums.hpp"

namespace packetgrid::pem {

namespace {
// Limits are kept below 4e18 so that twice a sum of powers (at most 1e18 uW in a valid
// fleet, step_sums.hpp) and a limit never overflow int64.
constexpr double kLimitCapUw = 4e18;

std::int64_t clamp_to_limit(double x_uw) {
    return static_cast<std::int64_t>(std::clamp(x_uw, -kLimitCapUw, kLimitCapUw));
}

int direction_index(bool charge) {
    return charge ? 0 : 1;
}

std::int64_t magnitude(std::int64_t power_uw) {
    return power_uw < 0 ? -power_uw : power_uw;
}

// Whether every request of a bucket is granted whatever their order inside it, from the
// totals after it (count, power): the rule admits its last request even if that request
// were the whole bucket's power (the closest rule's S_(k-1) + S_k <= 2 S_k).
bool admits_whole_bucket(const CutoffRule& r, std::int64_t count_after, std::int64_t after_uw) {
    if (count_after > r.max_grants || after_uw > r.max_power_uw) return false;
    return r.kind == CutoffRule::Kind::kThreshold ? after_uw <= r.limit_uw
                                                  : 2 * after_uw < r.limit_uw;
}

GrantCutoff everything_of(const CutoffRule& r) {
    GrantCutoff c;
    c.kind = r.kind;
    c.charge = r.charge;
    c.everything = true;
    return c;
}
}  // namespace

std::int64_t request_power_uw(float power_kw) {
    return to_fixed(static_cast<double>(power_kw) * 1e3 * kFixedPerW);
}

BucketTotals::BucketTotals() : count(2 * kPriorityBuckets, 0), power_uw(2 * kPriorityBuckets, 0) {}

void BucketTotals::clear() {
    std::fill(count.begin(), count.end(), 0);
    std::fill(power_uw.begin(), power_uw.end(), 0);
}

void BucketTotals::add(const KeyedRequest& r) {
    const auto i = static_cast<std::size_t>(direction_index(r.charge()) * kPriorityBuckets +
                                            priority_bucket(r.key));
    ++count[i];
    power_uw[i] += magnitude(r.power_uw);
}

void BucketTotals::add(const BucketTotals& o) {
    for (std::size_t i = 0; i < count.size(); ++i) {
        count[i] += o.count[i];
        power_uw[i] += o.power_uw[i];
    }
}

bool CutoffRule::admits(std::int64_t k, std::int64_t before_uw, std::int64_t after_uw) const {
    switch (kind) {
        case Kind::kNone:
            return false;
        case Kind::kAll:
            return true;
        case Kind::kThreshold:
            return k <= max_grants && after_uw <= max_power_uw && after_uw <= limit_uw;
        case Kind::kClosest:
            return k <= max_grants && after_uw <= max_power_uw && before_uw + after_uw < limit_uw;
    }
    return false;
}

CutoffRule make_cutoff_rule(
    bool closest, double gap_mw, std::int64_t max_grants, double max_power_mw, bool grant_all) {
    CutoffRule r;
    if (grant_all) {
        r.kind = CutoffRule::Kind::kAll;
        return r;
    }
    const double gap_uw = gap_mw * 1e6 * kFixedPerW;
    if (!std::isfinite(gap_uw) || gap_uw == 0.0) return r;  // kNone
    r.charge = gap_uw > 0.0;
    const double g = std::abs(gap_uw);
    // S_k <= g holds for the integer S_k exactly when S_k <= floor(g); X < 2g exactly when
    // X < ceil(2g).
    r.kind = closest ? CutoffRule::Kind::kClosest : CutoffRule::Kind::kThreshold;
    r.limit_uw = clamp_to_limit(closest ? std::ceil(2.0 * g) : std::floor(g));
    if (max_grants > 0) r.max_grants = max_grants;
    // The 1e-9 MW of slack keeps a cap equal to a sum of packets from refusing the last one
    // to rounding in the caller's MW arithmetic.
    if (std::isfinite(max_power_mw))
        r.max_power_uw = clamp_to_limit(std::floor((max_power_mw + 1e-9) * 1e6 * kFixedPerW));
    if (r.limit_uw <= 0 || r.max_power_uw <= 0) r.kind = CutoffRule::Kind::kNone;
    return r;
}

bool GrantCutoff::grants(const KeyedRequest& r) const {
    if (kind == CutoffRule::Kind::kAll) return true;
    if (kind == CutoffRule::Kind::kNone || r.charge() != charge) return false;
    if (everything) return true;
    return r.key != key ? r.key < key : r.device < device;
}

CutoffSearch find_cutoff_bucket(const CutoffRule& rule, const BucketTotals& totals) {
    CutoffSearch s;
    if (rule.kind == CutoffRule::Kind::kAll || rule.kind == CutoffRule::Kind::kNone) {
        s.done = true;
        s.cutoff.kind = rule.kind;
        return s;
    }
    const auto base = static_cast<std::size_t>(direction_index(rule.charge) * kPriorityBuckets);
    std::int64_t count = 0, power = 0;
    for (int b = 0; b < kPriorityBuckets; ++b) {
        const auto i = base + static_cast<std::size_t>(b);
        if (totals.count[i] == 0) continue;
        const std::int64_t count_after = count + totals.count[i];
        const std::int64_t after = power + totals.power_uw[i];
        if (!admits_whole_bucket(rule, count_after, after)) {
            s.bucket = b;
            s.count_before = count;
            s.power_before_uw = power;
            return s;
        }
        count = count_after;
        power = after;
    }
    s.done = true;  // every request of the direction is granted
    s.cutoff = everything_of(rule);
    return s;
}

GrantCutoff resolve_cutoff(const CutoffRule& rule,
                           const CutoffSearch& search,
                           std::vector<KeyedRequest> requests) {
    if (search.done) return search.cutoff;
    std::sort(requests.begin(), requests.end());
    std::int64_t k = search.count_before, power = search.power_before_uw;
    GrantCutoff c;
    c.kind = rule.kind;
    c.charge = rule.charge;
    for (const KeyedRequest& r : requests) {
        const std::int64_t after = power + magnitude(r.power_uw);
        if (!rule.admits(++k, power, after)) {
            c.key = r.key;
            c.device = r.device;
            return c;
        }
        power = after;
    }
    // The whole bucket is granted (only the closest rule's test can be this conservative);
    // its test failing means the first request after it is refused: stop at the next bucket.
    if (search.bucket + 1 == kPriorityBuckets) return everything_of(rule);
    c.key = static_cast<std::uint64_t>(search.bucket + 1) << (64 - kPriorityBucketBits);
    c.device = 0;
    return c;
}

GrantedTotals granted_totals(const BucketTotals& totals,
                             const CutoffSearch& search,
                             const GrantCutoff& cutoff,
                             std::span<const KeyedRequest> bucket_entries) {
    GrantedTotals g;
    std::int64_t count[2] = {0, 0}, power[2] = {0, 0};  // [direction]
    auto whole_direction = [&](bool charge) {
        const auto base = static_cast<std::size_t>(direction_index(charge) * kPriorityBuckets);
        for (int b = 0; b < kPriorityBuckets; ++b) {
            count[direction_index(charge)] += totals.count[base + static_cast<std::size_t>(b)];
            power[direction_index(charge)] += totals.power_uw[base + static_cast<std::size_t>(b)];
        }
    };
    if (cutoff.kind == CutoffRule::Kind::kAll) {
        whole_direction(true);
        whole_direction(false);
    } else if (cutoff.kind != CutoffRule::Kind::kNone && cutoff.everything) {
        whole_direction(cutoff.charge);
    } else if (cutoff.kind != CutoffRule::Kind::kNone) {
        // The buckets before the cutoff's, then its granted entries.
        const int d = direction_index(cutoff.charge);
        count[d] = search.count_before;
        power[d] = search.power_before_uw;
        for (const KeyedRequest& r : bucket_entries)
            if (cutoff.grants(r)) ++count[d], power[d] += magnitude(r.power_uw);
    }
    g.charge_grants = count[0];
    g.discharge_grants = count[1];
    g.power_uw = power[0] - power[1];
    g.abs_power_uw = power[0] + power[1];
    return g;
}

std::vector<KeyedRequest> bucket_requests(std::span<const KeyedRequest> requests,
                                          const CutoffRule& rule,
                                          const CutoffSearch& search) {
    std::vector<KeyedRequest> out;
    if (search.done) return out;
    for (const KeyedRequest& r : requests)
        if (r.charge() == rule.charge && priority_bucket(r.key) == search.bucket) out.push_back(r);
    return out;
}

}  // namespace packetgrid::pem
