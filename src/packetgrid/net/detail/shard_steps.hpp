// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: what a shard does with its closed steps (docs/scale-out.md,
// "One step, and how it is closed"). Each step's integer sums and its requests' bucket totals go to
// the aggregator, the requests are kept, keyed, until the aggregator's cutoff for the step
// comes (a query for the cutoff's bucket answered with its entries meanwhile), and the
// cutoff is applied to them. NATS delivers at most once, so a shard sends its unanswered
// messages again each second until the cutoff comes.

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "packetgrid/net/detail/lockstep_policy.hpp"
#include "packetgrid/net/shard_protocol.hpp"

namespace packetgrid::net::detail {

class ShardSteps final : public StepSink {
  public:
    explicit ShardSteps(ShardPlace place) : place_(place) {}
    /// The policy whose steps these are (set once, before the first step closes).
    void attach(LockstepPolicy& policy) { policy_ = &policy; }

    void step_closed(Registry& reg,
                     std::int64_t step,
                     const HubSums& sums,
                     std::vector<PendingRequest>& pending,
                     double t_s) override;
    /// The aggregator's round-2 query: the requests of the queried bucket, to the broker.
    bool query(Registry& reg, const CutoffQuery& q, double t_s, std::string* why);
    /// The aggregator's decision: grants, denies and the go for the next step join `out`.
    bool cutoff(Registry& reg, const CutoffDecision& c, double t_s, Replies& out, std::string* why);
    /// Sends the unanswered messages again when a second has passed since the last time.
    void resend(double t_s);
    std::vector<BrokerMessage> take_outbox();

    // How often a shard sends its unanswered messages again, s.
    static constexpr double kResendS = 1.0;

  private:
    void send(std::int64_t step, BrokerMessage m, double t_s);

    ShardPlace place_;
    LockstepPolicy* policy_ = nullptr;
    // The requests of each step reported and not yet decided by the aggregator.
    std::map<std::int64_t, std::vector<PendingRequest>> reported_requests_;
    // The last messages to the aggregator, by step, sent again until its cutoff comes (a
    // node that dies takes what it was carrying with it).
    std::vector<std::pair<std::int64_t, BrokerMessage>> unanswered_;
    std::vector<BrokerMessage> outbox_;
    double sent_s_ = 0.0;
    std::vector<std::uint8_t> granted_;
};

}  // namespace packetgrid::net::detail
