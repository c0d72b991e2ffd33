// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/lockstep_policy.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace packetgrid::net::detail {

namespace {

// The step of a device's latest report (the one before the first if it has none yet).
std::int64_t latest_step(const Device& d, std::int64_t collecting) {
    if (d.has_ahead) return d.ahead.step;
    if (d.reported) return d.status.step;
    return collecting - 1;
}

float request_kw(const Device& d, PacketMode mode) {
    return static_cast<float>(mode == PacketMode::kCharge ? d.rating_kw : -d.rating_kw);
}

}  // namespace

void LockstepPolicy::request(
    const Registry& reg, std::uint32_t slot, std::uint64_t seq, PacketMode mode, double t_s) {
    pending_.push_back({slot, seq, mode, t_s, latest_step(reg.devices[slot], collecting_) + 1, {}});
}

void LockstepPolicy::status(Device& d, const Status& s, bool* counts) {
    if (!started_ && s.step >= 0) {
        // The step of the first report is the first to collect: 0 at a run's start, the
        // devices' current step for a shard started again mid-run; the decisions before it
        // were someone else's (a cutoff for them is late).
        started_ = true;
        collecting_ = s.step;
        decided_ = s.step - 1;
    }
    *counts = s.step == collecting_ && (!d.reported || d.status.step != collecting_);
    if (d.reported && d.status.step == collecting_ && s.step == collecting_ + 1) {
        // A report of the next step before this one is complete (the devices' first two
        // come together): it waits its turn.
        d.ahead = s;
        d.has_ahead = true;
    } else {
        d.reported = true;
        d.status = s;
    }
}

void LockstepPolicy::counted(Registry& reg, double t_s) {
    // A step's deadline runs from its first report: before it, the devices may still be
    // saying hello (a million of them take seconds) or running the step.
    if (reported_++ == 0) collecting_since_s_ = t_s;
    complete_steps(reg, false, t_s);
}

void LockstepPolicy::device_offline(const Device& d) {
    if (d.reported && d.status.step == collecting_) --reported_;
}

void LockstepPolicy::connections_closed(Registry& reg, double t_s) {
    // The pending requests of devices gone offline go with them.
    std::erase_if(pending_, [&](const Pending& p) { return !reg.devices[p.slot].online; });
    complete_steps(reg, false, t_s);
}

void LockstepPolicy::tick(Registry& reg, double t_s) {
    if (!unanswered_.empty() && t_s - sent_s_ >= kResendS) {
        for (const auto& [step, m] : unanswered_) reg.broker_out.push_back(m);
        sent_s_ = t_s;
    }
    if (reg.online > 0 && reported_ > 0 && reported_ < reg.online &&
        t_s - collecting_since_s_ >= deadline_)
        complete_steps(reg, true, t_s);
}

// Closes the step being collected once every online device reported it, or (`deadline`)
// with those missing standing in; then any step the devices already reported after it.
void LockstepPolicy::complete_steps(Registry& reg, bool deadline, double t_s) {
    while (reg.online > 0 && (reported_ == reg.online || deadline)) {
        deadline = false;
        const std::int64_t step = collecting_;
        const HubSums sums =
            reg.sum([&](const Device& d) { return d.reported && d.status.step == step; });
        const pem::FleetStepStats stats = stats_of(sums);
        if (reg.options.role == HubRole::kShard)
            report_to_aggregator(reg, step, sums, t_s);
        else if (reg.has_before)
            reg.publish(collecting_, period_, stats, sums.missing);
        reg.before = stats;
        reg.has_before = true;
        ++collecting_;
        collecting_since_s_ = t_s;
        reported_ = 0;
        for (auto& d : reg.devices) {
            if (d.has_ahead) {
                d.status = d.ahead;
                d.has_ahead = false;
            }
            reported_ += d.online && d.reported && d.status.step == collecting_;
        }
    }
}

// A shard's report of `step`: its sums as they are, and the bucket totals of the step's
// requests, which it keeps, keyed, until the aggregator's cutoff.
void LockstepPolicy::report_to_aggregator(Registry& reg,
                                          std::int64_t step,
                                          const HubSums& sums,
                                          double t_s) {
    const DeviceHubOptions& o = reg.options;
    ShardReport r;
    r.vpp = o.vpp;
    r.shard = o.shard;
    r.shards = o.shards;
    r.step = step;
    r.sums = sums.sums;
    r.e_cap = sums.e_cap;
    r.devices = sums.online;
    r.missing = sums.missing;
    const pem::PriorityKeys key(o.seed, o.step_offset + static_cast<std::uint64_t>(step));
    auto& held = reported_requests_[step];
    for (Pending& p : pending_) {
        if (p.step > step) continue;
        const Device& d = reg.devices[p.slot];
        p.keyed = {key(d.id), d.id, pem::request_power_uw(request_kw(d, p.mode))};
        r.totals.add(p.keyed);
        held.push_back(p);
    }
    std::erase_if(pending_, [&](const Pending& p) { return p.step <= step; });
    unanswered_.push_back({step, {shard_report_subject(o.vpp, o.shard), encode(r)}});
    reg.broker_out.push_back(unanswered_.back().second);
    sent_s_ = t_s;  // sent again only if the cutoff has not come a second from now
    ++reg.counters.steps_published;
    if (sums.missing > 0) {
        ++reg.counters.steps_incomplete;
        reg.counters.reports_missing += sums.missing;
    }
}

void LockstepPolicy::answer(Registry& reg,
                            std::vector<Pending>& requests,
                            const std::vector<std::uint8_t>& granted,
                            std::int64_t step,
                            double t_s,
                            AddressedReplies& replies) {
    for (std::size_t i = 0; i < requests.size(); ++i) {
        Device& d = reg.devices[requests[i].slot];
        ServerMessage reply;
        if (granted[i] != 0) {
            // In the devices' time: the step whose status names it (Registry::settle_packet).
            reply = reg.grant(d, requests[i].seq, requests[i].mode,
                              static_cast<double>(step) * reg.options.step_s);
            ++period_.grants;
            // A shard's device gone since its step closed: granted as the aggregator
            // counted it, and lost at once (the ledger's identity holds).
            if (!d.online) {
                reg.end_packet(d, &HubCounters::packets_lost);
                continue;
            }
        } else if (!d.online) {
            ++reg.counters.denies;
            continue;
        } else {
            ++reg.counters.denies;
            reply = Deny{d.id, requests[i].seq};
        }
        latency_ms_.add(1e3 * (t_s - requests[i].t_s));
        replies.emplace_back(d.connection, reply);
    }
    requests.clear();
    std::vector<ConnectionId> connections;
    for (const auto& d : reg.devices)
        if (d.online) connections.push_back(d.connection);
    std::sort(connections.begin(), connections.end());
    connections.erase(std::unique(connections.begin(), connections.end()), connections.end());
    for (const ConnectionId c : connections) replies.emplace_back(c, StepGo{step + 1});
    decided_ = step;
    collecting_since_s_ = t_s;  // the devices run the next step from now
    ++reg.counters.periods;
}

bool LockstepPolicy::reference(
    Registry& reg, std::int64_t step, double p_ref_mw, double t_s, AddressedReplies& replies) {
    if (step <= decided_) return false;
    if (step == collecting_) {  // its reports are still coming
        waiting_ = std::pair(step, p_ref_mw);
        return true;
    }
    if (step != collecting_ - 1) return false;
    // The step's requests decided together, in priority-key order, as in-process.
    batch_.clear();
    for (const auto& p : pending_) {
        const Device& d = reg.devices[p.slot];
        batch_.push_back({d.id, request_kw(d, p.mode)});
    }
    granted_.assign(batch_.size(), 0);
    const pem::DecisionInput in = pem::period_input(
        reg.options.step_offset + static_cast<std::uint64_t>(step), reg.before, p_ref_mw);
    const pem::DecisionResult r = reg.coordinator.decide(in, batch_, granted_);
    period_ = Period{p_ref_mw, in.p_target_mw, r.requests, 0};
    reg.counters.requests_decided += r.requests;
    answer(reg, pending_, granted_, step, t_s, replies);
    return true;
}

void LockstepPolicy::flush(Registry& reg, double t_s, AddressedReplies& replies) {
    if (!waiting_ || waiting_->first != collecting_ - 1) return;
    const auto [step, p_ref] = *waiting_;
    waiting_.reset();
    reference(reg, step, p_ref, t_s, replies);
}

bool LockstepPolicy::query(Registry& reg, const CutoffQuery& q, double t_s, std::string* why) {
    if (!started_ || q.step <= decided_) {  // its predecessor's step, or one decided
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
    e.shard = reg.options.shard;
    e.step = q.step;
    e.charge = q.charge;
    e.bucket = q.bucket;
    for (const Pending& p : it->second)
        if (p.keyed.charge() == q.charge && pem::priority_bucket(p.keyed.key) == q.bucket)
            e.requests.push_back(p.keyed);
    unanswered_.push_back({q.step, {shard_entries_subject(e.vpp, e.shard), encode(e)}});
    reg.broker_out.push_back(unanswered_.back().second);
    sent_s_ = t_s;
    return true;
}

bool LockstepPolicy::cutoff(Registry& reg,
                            const CutoffDecision& c,
                            double t_s,
                            AddressedReplies& replies,
                            std::string* why) {
    if (c.step <= decided_) {  // sent again while this shard's report was on its way
        ++reg.counters.broker_duplicates;
        return true;
    }
    if (!started_) {  // a shard started again: the step is its predecessor's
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
    const bool absent =
        std::find(c.absent.begin(), c.absent.end(), reg.options.shard) != c.absent.end();
    std::vector<Pending> requests = std::move(it->second);
    reported_requests_.erase(reported_requests_.begin(), std::next(it));
    std::erase_if(unanswered_, [&](const auto& u) { return u.first <= c.step; });
    granted_.assign(requests.size(), 0);
    if (!absent)
        for (std::size_t i = 0; i < requests.size(); ++i)
            granted_[i] = c.cutoff.grants(requests[i].keyed) ? 1 : 0;
    period_ = Period{0.0, 0.0, static_cast<std::int64_t>(requests.size()), 0};
    reg.counters.requests_decided += period_.requests;
    answer(reg, requests, granted_, c.step, t_s, replies);
    return true;
}

}  // namespace packetgrid::net::detail
