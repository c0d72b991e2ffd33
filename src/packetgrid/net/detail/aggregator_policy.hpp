// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the aggregator of a sharded VPP (docs/scale-out.md). It holds
// no device: each step it combines the shards' integer sums into the VPP's report for the
// grid side and, on the grid's reference, runs the grant cutoff over the shards' bucket
// totals (a second round for the cutoff's bucket when needed) with the VPP's one
// coordinator, whose ledger takes exactly what the shards grant.

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "packetgrid/net/detail/hub_registry.hpp"
#include "packetgrid/net/shard_protocol.hpp"
#include "packetgrid/net/shard_reports.hpp"

namespace packetgrid::net::detail {

class AggregatorPolicy {
  public:
    AggregatorPolicy(int shards, double report_deadline_s);

    ShardReports::Outcome report(HubCore& hub, const ShardReport& r, double t_s);
    ShardReports::Outcome entries(HubCore& hub, const BucketEntries& e, double t_s);
    // Closes a step or a second round whose deadline has passed, without the shards that
    // have not answered.
    void tick(HubCore& hub, double t_s);
    // The grid's reference for `step`: its cutoff searched now, or once the step's reports
    // are in (true); false for a step out of turn.
    bool reference(HubCore& hub, std::int64_t step, double p_ref_mw, double t_s);
    std::vector<BrokerMessage> take_outbox();

    double reference_mw() const { return period_.p_ref_mw; }
    double target_mw() const { return period_.p_target_mw; }
    // From a step's cutoff to the close of the next step (every shard's devices ran it and
    // every shard reported it), ms.
    const std::vector<double>& step_completion_ms() const { return step_ms_.values(); }
    // The VPP as the last combined step shows it.
    HubState state(const HubCore& hub, double t_s) const;

  private:
    struct Round {
        std::int64_t step = 0;
        pem::CutoffRule rule;
        pem::CutoffSearch search;
        pem::BucketTotals totals;   // of the shards counted
        std::vector<int> included;  // the shards whose requests the decision counts
        BucketRound entries{1, 0};
        double since_s = 0.0;
    };
    void close_step(HubCore& hub, std::int64_t step, double t_s);
    // A reference that waited for the step just closed, decided now.
    void decide_waiting(HubCore& hub, double t_s);
    void search(HubCore& hub, Round round, double t_s);
    void decide(HubCore& hub, const Round& round, const pem::GrantCutoff& cutoff, double t_s);

    int shards_;
    ShardReports reports_;
    std::vector<std::optional<ShardReport>> last_;          // per shard: its stand-in when absent
    CombinedStep closed_;                                   // the step last closed
    std::int64_t closed_devices_ = 0, closed_missing_ = 0;  // absent shards' devices included
    std::int64_t collecting_ = 0, decided_ = -1;
    bool started_ = false;  // a report has come: collecting_ is the shards' step
    double deadline_ = 10.0;
    double opened_s_ = 0.0;  // when the first report of the step being collected came
    std::optional<std::pair<std::int64_t, double>> waiting_;
    std::optional<Round> round_;
    Period period_;
    std::int64_t absent_logged_ = 0;
    // The last query and cutoff, sent again until answered (see tick()).
    BrokerMessage last_query_, last_cutoff_;
    std::vector<BrokerMessage> outbox_;
    double resent_s_ = 0.0, decided_s_ = 0.0;
    LatencySample step_ms_;
    static constexpr double kResendS = 1.0;
};

}  // namespace packetgrid::net::detail
