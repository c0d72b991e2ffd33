// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the lockstep policy of a hub that holds devices (packetgrid hil
// --lockstep). Requests wait for their step's decision and are decided together; a step's
// state is closed once every online device has reported it, or at its deadline, and goes to
// the hub's StepSink: a whole hub publishes the step's report and decides on the grid's
// reference; a shard sends the step's integer sums and its requests' bucket totals to the
// aggregator and applies the cutoff it sends back (docs/scale-out.md).

#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include "packetgrid/net/detail/device_intake.hpp"

namespace packetgrid::net::detail {

/// A request waiting for its step's decision.
struct PendingRequest {
    std::uint32_t slot;
    std::uint64_t seq;
    PacketMode mode;
    double t_s;
    std::int64_t step;
    pem::KeyedRequest keyed;  // a shard's: keyed when its step closes
};

/// Where a closed step goes.
class StepSink {
  public:
    virtual ~StepSink() = default;
    /// Step `step` closed with the online devices' sums; `pending` holds every request not
    /// yet decided (a sink may take those of the step).
    virtual void step_closed(Registry& reg,
                             std::int64_t step,
                             const HubSums& sums,
                             std::vector<PendingRequest>& pending,
                             double t_s) = 0;
};

class LockstepPolicy final : public DevicePolicy {
  public:
    /// `enrolled`: the devices this hub serves, a shard's (null: every device). A whole hub
    /// collects step 0 first (a run's start); a shard the step of its first report, as one
    /// started again mid-run must.
    LockstepPolicy(StepSink& sink, double report_deadline_s, const ShardPlace* enrolled)
        : sink_(sink), started_(enrolled == nullptr), deadline_(report_deadline_s) {
        if (enrolled) enrolled_ = *enrolled;
    }

    bool admits(Registry& reg, ConnectionId c, const Hello& h, Replies& out) override;
    // A request; its step is the one after the device's latest report (a device sends its
    // requests of a step before its status of it, so they are in when the step closes).
    void request(Registry& reg,
                 Device& d,
                 std::uint64_t seq,
                 PacketMode mode,
                 double t_s,
                 Replies& out) override;
    void status(Registry& reg, Device& d, const Status& s, double t_s, Replies& out) override;
    void device_offline(const Device& d) override;
    void connections_closed(Registry& reg, double t_s, Replies& out) override;
    double reference_mw() const override { return period_.p_ref_mw; }
    double target_mw() const override { return period_.p_target_mw; }

    /// Closes a step whose deadline has passed.
    void tick(Registry& reg, double t_s, Replies& out);
    /// Whole hub: the grid's reference for `step`, decided now (its requests together, in
    /// priority-key order, as in-process) or once the step's reports are in.
    bool reference(Registry& reg, std::int64_t step, double p_ref_mw, double t_s, Replies& out);
    /// Answers a step's requests (granted[i] for requests[i]) and tells every connection
    /// with devices to run the next step; `period` is the decision's.
    void answer(Registry& reg,
                std::vector<PendingRequest>& requests,
                const std::vector<std::uint8_t>& granted,
                std::int64_t step,
                const Period& period,
                double t_s,
                Replies& out);
    /// Whether the devices have reported yet (before it, no step is theirs).
    bool started() const { return started_; }
    /// The last step decided (-1: none yet).
    std::int64_t decided() const { return decided_; }
    const Period& period() const { return period_; }
    std::span<const double> latency_ms() const { return latency_ms_.values(); }

  private:
    void complete_steps(Registry& reg, bool deadline, double t_s, Replies& out);
    /// Whether `s` names a step the hub may take from `d`; the refusal joins `out` if not.
    bool in_turn(Registry& reg, const Device& d, const Status& s, Replies& out);

    StepSink& sink_;
    std::optional<ShardPlace> enrolled_;
    Period period_;                // the step decided last
    std::int64_t collecting_ = 0;  // the step whose reports are awaited
    std::int64_t reported_ = 0;    // online devices that reported it
    std::int64_t decided_ = -1;    // the last step decided
    bool started_ = false;         // collecting_ is the devices' step (a shard: once reported)
    double deadline_ = 10.0;
    double collecting_since_s_ = 0.0;  // the step's first report, or its start
    std::optional<std::pair<std::int64_t, double>> waiting_;  // a reference early for its step
    std::vector<PendingRequest> pending_;
    std::vector<pem::PacketRequest> batch_;
    std::vector<std::uint8_t> granted_;
    LatencySample latency_ms_;
};

}  // namespace packetgrid::net::detail
