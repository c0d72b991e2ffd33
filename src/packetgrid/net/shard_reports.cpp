// SPDX-License-Identifier: MIT
#include "packetgrid/net/shard_reports.hpp"

#include <algorithm>

namespace packetgrid::net {

ShardReports::ShardReports(int shards) : shards_(shards) {}

ShardReports::Outcome ShardReports::add(const ShardReport& r) {
    if (r.shards != shards_ || r.shard < 0 || r.shard >= shards_) {
        ++counters_.refused;
        return Outcome::kRefused;
    }
    if (first_open_ < 0) first_open_ = r.step;
    if (r.step < first_open_) {
        ++counters_.late;
        return Outcome::kLate;
    }
    // Finding of a hostile probe: reports for distinct future steps grew these maps without
    // bound (2.7 GB from 60,000 messages). A shard reports a step only once the one before
    // it is decided, but for the first two, which come together.
    if (r.step > first_open_ + 1) {
        ++counters_.ahead;
        return Outcome::kAhead;
    }
    auto& seen = seen_[r.step];
    seen.resize(static_cast<std::size_t>(shards_), false);
    if (seen[static_cast<std::size_t>(r.shard)]) {
        ++counters_.duplicates;
        return Outcome::kDuplicate;
    }
    seen[static_cast<std::size_t>(r.shard)] = true;
    open_[r.step].push_back(r);
    ++counters_.accepted;
    return Outcome::kAccepted;
}

bool ShardReports::complete(std::int64_t step) const {
    const auto it = open_.find(step);
    return it != open_.end() && static_cast<int>(it->second.size()) == shards_;
}

int ShardReports::received(std::int64_t step) const {
    const auto it = open_.find(step);
    return it == open_.end() ? 0 : static_cast<int>(it->second.size());
}

CombinedStep ShardReports::close(std::int64_t step) {
    CombinedStep c;
    c.step = step;
    const auto it = open_.find(step);
    std::vector<bool> seen(static_cast<std::size_t>(shards_), false);
    if (it != open_.end()) {
        for (const ShardReport& r : it->second) {
            c.sums.add(r.sums);
            c.e_cap += r.e_cap;
            c.devices += r.devices;
            c.missing += r.missing;
            c.totals.add(r.totals);
            seen[static_cast<std::size_t>(r.shard)] = true;
        }
        c.reports = std::move(it->second);
    }
    for (int s = 0; s < shards_; ++s)
        if (!seen[static_cast<std::size_t>(s)]) c.absent.push_back(s);
    // Everything up to this step is closed: drop what is still open of it and before.
    first_open_ = std::max(first_open_, step + 1);
    open_.erase(open_.begin(), open_.upper_bound(step));
    seen_.erase(seen_.begin(), seen_.upper_bound(step));
    return c;
}

BucketRound::BucketRound(int shards, std::int64_t step, const std::vector<int>& expected)
    : shards_(shards),
      step_(step),
      seen_(static_cast<std::size_t>(shards), false),
      expected_(static_cast<std::size_t>(shards), expected.empty()) {
    for (const int s : expected)
        if (s >= 0 && s < shards) expected_[static_cast<std::size_t>(s)] = true;
    expected_count_ = static_cast<int>(std::count(expected_.begin(), expected_.end(), true));
}

std::vector<int> BucketRound::missing() const {
    std::vector<int> out;
    for (int s = 0; s < shards_; ++s)
        if (expected_[static_cast<std::size_t>(s)] && !seen_[static_cast<std::size_t>(s)])
            out.push_back(s);
    return out;
}

ShardReports::Outcome BucketRound::add(const BucketEntries& e) {
    // A round for a step after this one cannot exist: no query asked for it.
    if (e.shard < 0 || e.shard >= shards_ || e.step > step_ ||
        (e.step == step_ && !expected_[static_cast<std::size_t>(e.shard)])) {
        ++counters_.refused;
        return ShardReports::Outcome::kRefused;
    }
    if (e.step < step_) {
        ++counters_.late;
        return ShardReports::Outcome::kLate;
    }
    if (seen_[static_cast<std::size_t>(e.shard)]) {
        ++counters_.duplicates;
        return ShardReports::Outcome::kDuplicate;
    }
    seen_[static_cast<std::size_t>(e.shard)] = true;
    ++received_;
    requests_.insert(requests_.end(), e.requests.begin(), e.requests.end());
    ++counters_.accepted;
    return ShardReports::Outcome::kAccepted;
}

}  // namespace packetgrid::net
