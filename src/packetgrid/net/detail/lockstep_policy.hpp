// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the lockstep policy of a hub (packetgrid hil --lockstep).
// Requests wait for their step's decision and are decided together; a step's state is
// closed once every online device has reported it, or at its deadline. A whole hub then
// publishes the step's report and decides on the grid's reference; a shard sends the step's
// integer sums and its requests' bucket totals to the aggregator and applies the cutoff the
// aggregator sends back (docs/scale-out.md).

#include <cstdint>
#include <map>
#include <optional>
#include <utility>
#include <vector>

#include "packetgrid/net/detail/hub_registry.hpp"
#include "packetgrid/net/shard_protocol.hpp"

namespace packetgrid::net::detail {

class LockstepPolicy {
  public:
    // A request; its step is the one after the device's latest report (a device sends its
    // requests of a step before its status of it, so they are in when the step closes).
    void request(
        const Registry& reg, std::uint32_t slot, std::uint64_t seq, PacketMode mode, double t_s);
    // Stores a report; `counts` says whether it completes a device's report of the step
    // being collected.
    void status(Device& d, const Status& s, bool* counts);
    void counted(Registry& reg, double t_s);
    void device_offline(const Device& d);
    void connections_closed(Registry& reg, double t_s);
    void tick(Registry& reg, double t_s);
    // How often a shard sends its unanswered messages again, s.
    static constexpr double kResendS = 1.0;
    // Whole hub: the grid's reference for `step`.
    bool reference(
        Registry& reg, std::int64_t step, double p_ref_mw, double t_s, AddressedReplies& replies);
    void flush(Registry& reg, double t_s, AddressedReplies& replies);
    // Shard: the aggregator's round-2 query and its decision.
    bool query(Registry& reg, const CutoffQuery& q, double t_s, std::string* why);
    bool cutoff(Registry& reg,
                const CutoffDecision& c,
                double t_s,
                AddressedReplies& replies,
                std::string* why);

    void set_deadline(double s) { deadline_ = s; }
    double reference_mw() const { return period_.p_ref_mw; }
    double target_mw() const { return period_.p_target_mw; }
    const std::vector<double>& latency_ms() const { return latency_ms_.values(); }

  private:
    struct Pending {
        std::uint32_t slot;
        std::uint64_t seq;
        PacketMode mode;
        double t_s;
        std::int64_t step;
        pem::KeyedRequest keyed;  // a shard's: keyed when its step closes
    };
    void complete_steps(Registry& reg, bool deadline, double t_s);
    void report_to_aggregator(Registry& reg, std::int64_t step, const HubSums& sums, double t_s);
    // Replies to the step's requests (granted[i] for requests[i]) and the go for the next.
    void answer(Registry& reg,
                std::vector<Pending>& requests,
                const std::vector<std::uint8_t>& granted,
                std::int64_t step,
                double t_s,
                AddressedReplies& replies);

    Period period_;                // the step decided last
    std::int64_t collecting_ = 0;  // the step whose reports are awaited
    std::int64_t reported_ = 0;    // online devices that reported it
    std::int64_t decided_ = -1;    // the last step decided
    bool started_ = false;         // a report has come: collecting_ is the devices' step
    double deadline_ = 10.0;
    double collecting_since_s_ = 0.0;  // the step's first report, or its start
    std::optional<std::pair<std::int64_t, double>> waiting_;  // a reference early for its step
    std::vector<Pending> pending_;
    // A shard's requests of each step it reported and the aggregator has not decided.
    std::map<std::int64_t, std::vector<Pending>> reported_requests_;
    // A shard's last messages to the aggregator, sent again until its cutoff comes (NATS
    // delivers at most once: a node that dies takes what it was carrying with it).
    std::vector<std::pair<std::int64_t, BrokerMessage>> unanswered_;  // by step
    double sent_s_ = 0.0;
    std::vector<pem::PacketRequest> batch_;
    std::vector<std::uint8_t> granted_;
    LatencySample latency_ms_;
};

}  // namespace packetgrid::net::detail
