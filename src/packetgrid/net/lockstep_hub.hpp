// SPDX-License-Identifier: MIT
#pragma once
// A whole VPP in lockstep with the grid (packetgrid hil --lockstep; docs/protocol.md,
// "How the server decides"): a step's requests wait for the grid's reference of the step and are
// decided together, exactly as the in-process coordinator decides them; the devices run a step when
// told (StepGo), and the step's state is published once every online device has reported it
// (or at its deadline).

#include <memory>

#include "packetgrid/net/device_hub_base.hpp"

namespace packetgrid::net {

class LockstepHub final : public DeviceHubBase, public GridVpp, public TimedHub {
  public:
    /// Throws core::ConfigError for invalid options.
    explicit LockstepHub(const HubOptions& options);
    ~LockstepHub() override;

    HubRole role() const override { return HubRole::kWhole; }
    ShardPlace place() const override { return {}; }
    HubLatencies latencies() const override;

    bool lockstep() const override { return true; }
    /// The grid's reference for the period starting at `step`: decides the step's requests
    /// (once its state is complete) and appends the grants, denies and a StepGo{step + 1}
    /// for every connection with devices; a reference for a step not yet complete waits for
    /// it. False (and nothing done) if `step` is not the next one.
    bool reference(std::int64_t step, double p_ref_mw, double t_s, Replies& out) override;
    std::vector<PublishedState> take_published() override;
    void tick(double t_s, Replies& out) override;

    /// Starts the coordinator from another's memory (a copy taken after the in-process
    /// burn-in: the predictive rule's ledger of the last packet length's grants).
    void warm_start(const pem::Coordinator& coordinator);

  private:
    struct Impl;
    explicit LockstepHub(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
};

}  // namespace packetgrid::net
