// SPDX-License-Identifier: MIT
#pragma once
// One shard of a sharded VPP (docs/scale-out.md): the devices enrolled in it
// (shard_of_device), in lockstep. Each step's integer sums and its requests' bucket totals go
// to the aggregator over the broker; the aggregator's cutoff comes back and the shard grants
// and denies its own requests by it. The grid side never talks to a shard.

#include <memory>

#include "packetgrid/net/device_hub_base.hpp"

namespace packetgrid::net {

class ShardHub final : public DeviceHubBase, public BrokerPeer, public TimedHub {
  public:
    /// Throws core::ConfigError for invalid options or place.
    ShardHub(const HubOptions& options, ShardPlace place);
    ~ShardHub() override;

    HubRole role() const override { return HubRole::kShard; }
    ShardPlace place() const override;
    HubLatencies latencies() const override;

    /// The aggregator's query and cutoff of this VPP.
    std::vector<std::string> subscriptions() const override;
    /// A query is answered with the queried bucket's requests; a cutoff grants and denies
    /// the step's requests and tells every connection to run the next step (in `out`).
    bool broker_message(const BrokerSubject& subject,
                        const BrokerMessage& m,
                        double t_s,
                        Replies& out,
                        std::string* why) override;
    std::vector<BrokerMessage> take_broker_messages() override;
    /// Sends unanswered messages again each second, and closes a step at its deadline.
    void tick(double t_s, Replies& out) override;

  private:
    struct Impl;
    explicit ShardHub(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace packetgrid::net
