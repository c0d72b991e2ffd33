// SPDX-License-Identifier: MIT
#pragma once
// The aggregator's bookkeeping of one VPP's shard messages (docs/scale-out.md, "Subjects and
// messages"): a step is combined once each of the N shards has sent its report, and its
// cutoff's second round once each has sent its bucket's requests. NATS delivers each
// publisher's messages in order but interleaves publishers and may deliver twice after a
// reconnect, so messages are keyed by (step, shard): a second copy is a duplicate, a message
// for a step already closed is late; both are counted and dropped, never added twice. Only the
// open step and the next are held: a report further ahead is refused, so that what the
// aggregator holds is bounded by two steps of N reports whatever a publisher sends.

#include <cstdint>
#include <map>
#include <vector>

#include "packetgrid/net/shard_protocol.hpp"

namespace packetgrid::net {

/// A step's shard reports added up.
struct CombinedStep {
    std::int64_t step = 0;
    pem::StepSums sums;
    pem::FixedEnergy e_cap;
    std::int64_t devices = 0, missing = 0;
    pem::BucketTotals totals;
    /// Shards whose report was not there when the step was closed.
    std::vector<int> absent;
    /// The reports combined, in arrival order (the aggregator's round 2 may leave one out).
    std::vector<ShardReport> reports;
};

struct ShardMessageCounters {
    std::int64_t accepted = 0, duplicates = 0, late = 0, refused = 0, ahead = 0;
};

class ShardReports {
  public:
    explicit ShardReports(int shards);

    enum class Outcome { kAccepted, kDuplicate, kLate, kRefused, kAhead };
    /// Adds a report (kRefused: another shard count or a shard outside [0, N); kAhead: a step
    /// past the open one and the next). The first report accepted opens its step.
    Outcome add(const ShardReport& report);
    /// Whether every shard has reported `step`; how many have.
    bool complete(std::int64_t step) const;
    int received(std::int64_t step) const;
    /// The sums of `step` from the shards that reported it, closing the step: later reports
    /// of it and of every earlier step are late. `absent` lists the shards that had not.
    CombinedStep close(std::int64_t step);
    const ShardMessageCounters& counters() const { return counters_; }

  private:
    int shards_;
    std::int64_t first_open_ = -1;  // the open step: those before are closed (-1: none yet)
    std::map<std::int64_t, std::vector<ShardReport>> open_;
    std::map<std::int64_t, std::vector<bool>> seen_;
    ShardMessageCounters counters_;
};

/// Round 2 of one step's cutoff: the queried bucket's requests from each shard.
class BucketRound {
  public:
    /// `expected`: the shards whose entries the round waits for (empty: all of them).
    BucketRound(int shards, std::int64_t step, const std::vector<int>& expected = {});
    ShardReports::Outcome add(const BucketEntries& entries);
    bool complete() const { return received_ == expected_count_; }
    /// The expected shards that have not answered.
    std::vector<int> missing() const;
    /// The requests received so far, in arrival order (resolve_cutoff sorts them).
    const std::vector<pem::KeyedRequest>& requests() const { return requests_; }
    const ShardMessageCounters& counters() const { return counters_; }

  private:
    int shards_;
    std::int64_t step_;
    int received_ = 0, expected_count_ = 0;
    std::vector<bool> seen_, expected_;
    std::vector<pem::KeyedRequest> requests_;
    ShardMessageCounters counters_;
};

}  // namespace packetgrid::net
