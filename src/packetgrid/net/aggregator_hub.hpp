// SPDX-License-Identifier: MIT
#pragma once
// The aggregator of a sharded VPP (docs/scale-out.md): it holds no device. Each step it adds
// the shards' integer sums into the VPP's report for the grid side and, on the grid's
// reference, runs the grant cutoff over the shards' bucket totals (a second round for the
// cutoff's bucket when needed) with the VPP's one coordinator, whose ledger takes exactly
// what the shards grant. The grid side sees it as it sees a whole lockstep VPP.

#include <memory>

#include "packetgrid/net/hub.hpp"

namespace packetgrid::net {

class AggregatorHub final : public Hub, public GridVpp, public BrokerPeer, public TimedHub {
  public:
    /// Throws core::ConfigError for invalid options or a shard count outside [1, 1024].
    AggregatorHub(const HubOptions& options, int shards);
    ~AggregatorHub() override;
    AggregatorHub(const AggregatorHub&) = delete;
    AggregatorHub& operator=(const AggregatorHub&) = delete;

    const HubOptions& options() const override;
    HubRole role() const override { return HubRole::kAggregator; }
    ShardPlace place() const override;
    /// The VPP as the step it closed last shows it.
    HubState state(double t_s) const override;
    const HubCounters& counters() const override;
    HubLatencies latencies() const override;

    bool lockstep() const override { return true; }
    bool reference(std::int64_t step, double p_ref_mw, double t_s, Replies& out) override;
    std::vector<PublishedState> take_published() override;

    /// Every shard's reports and bucket entries (`pg.v1.<vpp>.shard.>`).
    std::vector<std::string> subscriptions() const override;
    bool broker_message(const BrokerSubject& subject,
                        const BrokerMessage& m,
                        double t_s,
                        Replies& out,
                        std::string* why) override;
    std::vector<BrokerMessage> take_broker_messages() override;
    /// Closes a step or a cutoff round at its deadline without the shards that have not
    /// answered, and sends the query or cutoff that is unanswered again each second.
    void tick(double t_s, Replies& out) override;

    /// Starts the coordinator from another's memory (a copy taken after the in-process
    /// burn-in).
    void warm_start(const pem::Coordinator& coordinator);

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace packetgrid::net
