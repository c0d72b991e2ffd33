// SPDX-License-Identifier: MIT
#pragma once
// What travels over NATS between the shards of a VPP and its aggregator, version 1
// (docs/scale-out.md, "Subjects and messages"). One report per shard and step (the step's
// integer sums and its requests' bucket totals, which also closes the step for that shard:
// NATS orders messages per connection only), then at most one query and one round of
// bucket entries, then the cutoff. JSON with integers only, so nothing rounds in transit.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "packetgrid/net/broker_subjects.hpp"
#include "packetgrid/pem/grant_cutoff.hpp"
#include "packetgrid/pem/step_sums.hpp"

namespace packetgrid::net {

/// shard -> aggregator, once per step: `pg.v1.<vpp>.shard.<i>.report`.
struct ShardReport {
    std::string vpp;
    int shard = 0, shards = 1;
    std::int64_t step = 0;
    pem::StepSums sums;
    pem::FixedEnergy e_cap;  ///< the shard's devices' capacity
    std::int64_t devices = 0, missing = 0;
    pem::BucketTotals totals;  ///< the step's requests, by direction and bucket
};

/// aggregator -> shards: `pg.v1.<vpp>.agg.query`: which bucket's requests to send.
struct CutoffQuery {
    std::string vpp;
    std::int64_t step = 0;
    bool charge = true;
    int bucket = 0;
};

/// shard -> aggregator: `pg.v1.<vpp>.shard.<i>.entries`: the queried bucket's requests.
struct BucketEntries {
    std::string vpp;
    int shard = 0;
    std::int64_t step = 0;
    std::vector<pem::KeyedRequest> requests;
    bool charge = true;  ///< the query answered: its direction and bucket
    int bucket = 0;
};

/// aggregator -> shards: `pg.v1.<vpp>.agg.cutoff`: the step's decision.
struct CutoffDecision {
    std::string vpp;
    std::int64_t step = 0;
    pem::GrantCutoff cutoff;
    /// Shards whose requests the decision did not count (their report or bucket entries
    /// came too late): they deny all their requests of the step.
    std::vector<int> absent;
};

/// The shard a device is enrolled in: a stable hash of its id (the same on every machine
/// and in every release of protocol v1), spread evenly over `shards`.
int shard_of_device(std::uint32_t device, int shards);

std::string encode(const ShardReport& m);
std::string encode(const CutoffQuery& m);
std::string encode(const BucketEntries& m);
std::string encode(const CutoffDecision& m);

/// Strict parsers: false with `why` naming the field for anything malformed, out of range
/// or of another type (a broker message is input like any other; it is counted and logged,
/// never trusted).
bool parse_shard_report(std::string_view text, ShardReport* out, std::string* why);
bool parse_cutoff_query(std::string_view text, CutoffQuery* out, std::string* why);
bool parse_bucket_entries(std::string_view text, BucketEntries* out, std::string* why);
bool parse_cutoff_decision(std::string_view text, CutoffDecision* out, std::string* why);

}  // namespace packetgrid::net
