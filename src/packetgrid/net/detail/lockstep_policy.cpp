// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/lockstep_policy.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "packetgrid/net/shard_protocol.hpp"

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

bool LockstepPolicy::admits(Registry& reg, ConnectionId c, const Hello& h, Replies& out) {
    if (!enrolled_) return true;
    const int home = shard_of_device(h.device, enrolled_->shards);
    if (home == enrolled_->shard) return true;
    reg.refuse(c,
               {ErrorCode::kWrongShard,
                fmt::format("device {} is enrolled in shard {} of {}, not in this shard ({})",
                            h.device, home, enrolled_->shards, enrolled_->shard),
                h.device},
               out);
    return false;
}

void LockstepPolicy::request(
    Registry& reg, Device& d, std::uint64_t seq, PacketMode mode, double t_s, Replies&) {
    pending_.push_back({reg.slot(d), seq, mode, t_s, latest_step(d, collecting_) + 1, {}});
}

// A first report at step 10^15 once froze the VPP (the hub collected that step, which no
// other device would report), and a device's report of an earlier step after its current
// one counted it twice: a device reports the open step or the next (the first two come
// together), never one before its own last.
bool LockstepPolicy::in_turn(Registry& reg, const Device& d, const Status& s, Replies& out) {
    const std::int64_t open = started_ ? collecting_ : std::max<std::int64_t>(s.step, 0);
    const std::int64_t own = d.reported || d.has_ahead ? latest_step(d, collecting_) : 0;
    if (s.step >= std::max<std::int64_t>(own, 0) && s.step <= open + 1) return true;
    reg.refuse(d.connection,
               {ErrorCode::kImplausible,
                s.step < 0 ? std::string("a lockstep report must carry its 'step'")
                           : fmt::format("'step' {} is out of turn: the VPP collects step {} (or "
                                         "the next), and a device's steps never go back (its "
                                         "last: {})",
                                         s.step, open, own),
                d.id, static_cast<std::int64_t>(s.seq)},
               out);
    return false;
}

void LockstepPolicy::status(Registry& reg, Device& d, const Status& s, double t_s, Replies& out) {
    if (!in_turn(reg, d, s, out)) return;
    if (!started_) {
        // The step of the first report is the first to collect: 0 at a run's start, the
        // devices' current step for a shard started again mid-run; the decisions before it
        // were someone else's (a cutoff for them is late).
        started_ = true;
        collecting_ = s.step;
        decided_ = s.step - 1;
    }
    const bool counts = s.step == collecting_ && (!d.reported || d.status.step != collecting_);
    if (d.reported && d.status.step == collecting_ && s.step == collecting_ + 1) {
        // A report of the next step before this one is complete (the devices' first two
        // come together): it waits its turn.
        d.ahead = s;
        d.has_ahead = true;
    } else {
        d.reported = true;
        d.status = s;
    }
    // A packet's time is the devices' (its steps), not the wall clock's.
    reg.settle_packet(d, s, static_cast<double>(s.step) * reg.options.step_s);
    if (!counts) return;
    // A step's deadline runs from its first report: before it, the devices may still be
    // saying hello (a million of them take seconds) or running the step.
    if (reported_++ == 0) collecting_since_s_ = t_s;
    complete_steps(reg, false, t_s, out);
}

void LockstepPolicy::device_offline(const Device& d) {
    if (d.reported && d.status.step == collecting_) --reported_;
}

void LockstepPolicy::connections_closed(Registry& reg, double t_s, Replies& out) {
    // The pending requests of devices gone offline go with them.
    std::erase_if(pending_, [&](const PendingRequest& p) { return !reg.devices[p.slot].online; });
    complete_steps(reg, false, t_s, out);
}

void LockstepPolicy::tick(Registry& reg, double t_s, Replies& out) {
    if (reg.online > 0 && reported_ > 0 && reported_ < reg.online &&
        t_s - collecting_since_s_ >= deadline_)
        complete_steps(reg, true, t_s, out);
}

// Closes the step being collected once every online device reported it, or (`deadline`)
// with those missing standing in; then any step the devices already reported after it; then
// decides a reference that waited for the last step closed.
void LockstepPolicy::complete_steps(Registry& reg, bool deadline, double t_s, Replies& out) {
    while (reg.online > 0 && (reported_ == reg.online || deadline)) {
        deadline = false;
        const std::int64_t step = collecting_;
        const HubSums sums =
            reg.sum([&](const Device& d) { return d.reported && d.status.step == step; });
        sink_.step_closed(reg, step, sums, pending_, t_s);
        reg.before = stats_of(sums);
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
    if (!waiting_ || waiting_->first != collecting_ - 1) return;
    const auto [step, p_ref] = *waiting_;
    waiting_.reset();
    reference(reg, step, p_ref, t_s, out);
}

void LockstepPolicy::answer(Registry& reg,
                            std::vector<PendingRequest>& requests,
                            const std::vector<std::uint8_t>& granted,
                            std::int64_t step,
                            const Period& period,
                            double t_s,
                            Replies& out) {
    period_ = period;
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
        out.emplace_back(d.connection, reply);
    }
    requests.clear();
    std::vector<ConnectionId> connections;
    for (const auto& d : reg.devices)
        if (d.online) connections.push_back(d.connection);
    std::sort(connections.begin(), connections.end());
    connections.erase(std::unique(connections.begin(), connections.end()), connections.end());
    for (const ConnectionId c : connections) out.emplace_back(c, StepGo{step + 1});
    decided_ = step;
    collecting_since_s_ = t_s;  // the devices run the next step from now
    ++reg.counters.periods;
}

bool LockstepPolicy::reference(
    Registry& reg, std::int64_t step, double p_ref_mw, double t_s, Replies& out) {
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
    reg.counters.requests_decided += r.requests;
    answer(reg, pending_, granted_, step, Period{p_ref_mw, in.p_target_mw, r.requests, 0}, t_s,
           out);
    return true;
}

}  // namespace packetgrid::net::detail
