// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/shard_steps.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace packetgrid::net::detail {

namespace {
float request_kw(const Device& d, PacketMode mode) {
    return static_cast<float>(mode == PacketMode::kCharge ? d.rating_kw : -d.rating_kw);
}
}  // namespace

void ShardSteps::send(std::int64_t step, BrokerMessage m, double t_s) {
    unanswered_.push_back({step, std::move(m)});
    outbox_.push_back(unanswered_.back().second);
    sent_s_ = t_s;  // sent again only if the cutoff has not come a second from now
}

// A shard's report of `step`: its sums as they are, and the bucket totals of the step's
// requests, which it keeps, keyed, until the aggregator's cutoff.
void ShardSteps::step_closed(Registry& reg,
                             std::int64_t step,
                             const HubSums& sums,
                             std::vector<PendingRequest>& pending,
                             double t_s) {
    const HubOptions& o = reg.options;
    ShardReport r;
    r.vpp = o.vpp;
    r.shard = place_.shard;
    r.shards = place_.shards;
    r.step = step;
    r.sums = sums.sums;
    r.e_cap = sums.e_cap;
    r.devices = sums.online;
    r.missing = sums.missing;
    const pem::PriorityKeys key(o.seed, o.step_offset + static_cast<std::uint64_t>(step));
    auto& held = reported_requests_[step];
    for (PendingRequest& p : pending) {
        if (p.step > step) continue;
        const Device& d = reg.devices[p.slot];
        p.keyed = {key(d.id), d.id, pem::request_power_uw(request_kw(d, p.mode))};
        r.totals.add(p.keyed);
        held.push_back(p);
    }
    std::erase_if(pending, [&](const PendingRequest& p) { return p.step <= step; });
    send(step, {shard_report_subject(o.vpp, place_.shard), encode(r)}, t_s);
    ++reg.counters.steps_published;
    if (sums.missing > 0) {
        ++reg.counters.steps_incomplete;
        reg.counters.reports_missing += sums.missing;
    }
}

bool ShardSteps::query(Registry& reg, const CutoffQuery& q, double t_s, std::string* why) {
    if (!policy_->started() || q.step <= policy_->decided()) {  // a predecessor's, or decided
        ++reg.counters.broker_late;
        return true;
    }
    const auto it = reported_requests_.find(q.step);
    if (it == reported_requests_.end()) {
        *why = fmt::format("a query for step {}, which this shard holds no requests of", q.step);
        return false;
    }
    BucketEntries e;
    e.vpp = reg.options.vpp;
    e.shard = place_.shard;
    e.step = q.step;
    e.charge = q.charge;
    e.bucket = q.bucket;
    for (const PendingRequest& p : it->second)
        if (p.keyed.charge() == q.charge && pem::priority_bucket(p.keyed.key) == q.bucket)
            e.requests.push_back(p.keyed);
    send(q.step, {shard_entries_subject(e.vpp, e.shard), encode(e)}, t_s);
    return true;
}

bool ShardSteps::cutoff(
    Registry& reg, const CutoffDecision& c, double t_s, Replies& out, std::string* why) {
    if (c.step <= policy_->decided()) {  // sent again while this shard's report was on its way
        ++reg.counters.broker_duplicates;
        return true;
    }
    if (!policy_->started()) {  // a shard started again: the step is its predecessor's
        ++reg.counters.broker_late;
        return true;
    }
    const auto it = reported_requests_.find(c.step);
    if (it == reported_requests_.end()) {
        *why = fmt::format("a cutoff for step {}, which this shard has not reported", c.step);
        return false;
    }
    // A shard the decision did not count denies all its requests: granting any would put
    // packets in the fleet that the aggregator's ledger does not hold.
    const bool absent = std::find(c.absent.begin(), c.absent.end(), place_.shard) != c.absent.end();
    std::vector<PendingRequest> requests = std::move(it->second);
    reported_requests_.erase(reported_requests_.begin(), std::next(it));
    std::erase_if(unanswered_, [&](const auto& u) { return u.first <= c.step; });
    granted_.assign(requests.size(), 0);
    if (!absent)
        for (std::size_t i = 0; i < requests.size(); ++i)
            granted_[i] = c.cutoff.grants(requests[i].keyed) ? 1 : 0;
    const Period period{0.0, 0.0, static_cast<std::int64_t>(requests.size()), 0};
    reg.counters.requests_decided += period.requests;
    policy_->answer(reg, requests, granted_, c.step, period, t_s, out);
    return true;
}

void ShardSteps::resend(double t_s) {
    if (unanswered_.empty() || t_s - sent_s_ < kResendS) return;
    for (const auto& [step, m] : unanswered_) outbox_.push_back(m);
    sent_s_ = t_s;
}

std::vector<BrokerMessage> ShardSteps::take_outbox() {
    std::vector<BrokerMessage> out;
    out.swap(outbox_);
    return out;
}

}  // namespace packetgrid::net::detail
