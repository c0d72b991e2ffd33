// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the online policy of a whole hub (paced runs). The server's
// clock starts each period; a request is decided as it is read, against the coordinator's
// running estimate of the period (pem::Coordinator::decide_one).

#include "packetgrid/net/detail/device_intake.hpp"

namespace packetgrid::net::detail {

class OnlinePolicy final : public DevicePolicy {
  public:
    explicit OnlinePolicy(double report_deadline_s) : deadline_(report_deadline_s) {}

    bool admits(Registry&, ConnectionId, const Hello&, Replies&) override { return true; }
    void request(Registry& reg,
                 Device& d,
                 std::uint64_t seq,
                 PacketMode mode,
                 double t_s,
                 Replies& out) override;
    void status(Registry& reg, Device& d, const Status& s, double t_s, Replies& out) override;
    void device_offline(const Device&) override {}
    void connections_closed(Registry&, double, Replies&) override {}
    double reference_mw() const override { return p_ref_mw_; }
    double target_mw() const override { return period_.p_target_mw; }

    /// Starts a period at `t_s`: publishes the state of the one just ended and latches the
    /// reference for the next.
    void begin_period(Registry& reg, double t_s);
    /// The reference the next period follows (the one in progress keeps its own).
    void set_reference(double p_ref_mw) { p_ref_mw_ = p_ref_mw; }

  private:
    double p_ref_mw_ = 0.0;    // as last set: the next period follows it
    Period period_;            // the period in progress
    std::uint64_t index_ = 0;  // periods begun
    double deadline_ = 10.0, last_published_s_ = 0.0;
};

}  // namespace packetgrid::net::detail
