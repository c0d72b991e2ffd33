// SPDX-License-Identifier: MIT
#pragma once
// A whole VPP decided online (paced runs; docs/protocol.md, "How the server decides"): the server's
// clock starts each decision period, and each request is decided as it arrives, against the
// coordinator's running estimate of the period, by the same pem::Coordinator as in-process.
// The state the grid sees is the sum of the devices' own reports of the period.

#include <memory>

#include "packetgrid/net/device_hub_base.hpp"

namespace packetgrid::net {

class OnlineHub final : public DeviceHubBase, public GridVpp {
  public:
    /// Throws core::ConfigError for invalid options. Period 0 begins at server time 0.
    explicit OnlineHub(const HubOptions& options);
    ~OnlineHub() override;

    HubRole role() const override { return HubRole::kWhole; }
    ShardPlace place() const override { return {}; }
    HubLatencies latencies() const override { return {}; }

    bool lockstep() const override { return false; }
    /// The reference the next period follows (the one in progress keeps its own); `step` is
    /// not used. Always true.
    bool reference(std::int64_t step, double p_ref_mw, double t_s, Replies& out) override;
    std::vector<PublishedState> take_published() override;

    /// Starts a decision period at `t_s`: expired packets complete, the state of the period
    /// just ended is published (the sum of the latest status reports), and the target of the
    /// next is the devices' baselines plus the reference (P_target = P_base + P_ref, as
    /// in-process).
    void begin_period(double t_s);
    /// The durable state's devices, and its reference for the next period.
    void restore(const DurableHub& saved, double t_s) override;

  private:
    struct Impl;
    explicit OnlineHub(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace packetgrid::net
