// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/online_policy.hpp"

namespace packetgrid::net::detail {

void OnlinePolicy::request(
    Registry& reg, Device& d, std::uint64_t seq, PacketMode mode, double t_s, Replies& out) {
    ++period_.requests;
    ++reg.counters.requests_decided;
    const float p_kw = static_cast<float>(mode == PacketMode::kCharge ? d.rating_kw : -d.rating_kw);
    // A device already running a packet has nothing to ask for.
    if (!d.packet && reg.coordinator.decide_one({d.id, p_kw})) {
        out.emplace_back(d.connection, reg.grant(d, seq, mode, t_s));
        ++period_.grants;
    } else {
        ++reg.counters.denies;
        out.emplace_back(d.connection, Deny{d.id, seq});
    }
}

void OnlinePolicy::status(Registry& reg, Device& d, const Status& s, double t_s, Replies&) {
    d.reported = true;
    d.status = s;
    reg.settle_packet(d, s, t_s);
}

// Each period publishes the sum of every online device's latest report. A device silent for
// longer than the deadline is counted missing (its last report stands in); one that never
// reported holds the state back until the deadline, then stands in with its ledger entry:
// before it, a partial sum would look like a fleet that lost its load.
void OnlinePolicy::begin_period(Registry& reg, double t_s) {
    const std::int64_t period = static_cast<std::int64_t>(index_);
    std::int64_t missing = 0, never = 0;
    const pem::FleetStepStats stats = reg.aggregate(
        [&](const Device& d) {
            never += !d.reported;
            return d.reported && t_s - d.last_report_s <= deadline_;
        },
        &missing);
    const bool due = reg.online > 0 && (never == 0 || t_s - last_published_s_ >= deadline_);
    if (due) {
        if (reg.has_before) reg.publish(period, period_, stats, missing);
        reg.before = stats;
        reg.has_before = true;
        last_published_s_ = t_s;
    }
    const pem::DecisionInput in =
        pem::period_input(reg.options.step_offset + index_++, stats, p_ref_mw_);
    period_ = Period{p_ref_mw_, in.p_target_mw, 0, 0};
    reg.coordinator.begin_period(in);
    ++reg.counters.periods;
}

}  // namespace packetgrid::net::detail
