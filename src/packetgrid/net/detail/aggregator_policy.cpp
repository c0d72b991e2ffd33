// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/aggregator_policy.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>

namespace packetgrid::net::detail {

namespace {
std::int64_t count_requests(const pem::BucketTotals& totals) {
    std::int64_t n = 0;
    for (const std::int64_t k : totals.count) n += k;
    return n;
}
}  // namespace

AggregatorPolicy::AggregatorPolicy(int shards, double report_deadline_s)
    : shards_(shards),
      reports_(shards),
      last_(static_cast<std::size_t>(shards)),
      deadline_(report_deadline_s) {}

ShardReports::Outcome AggregatorPolicy::report(HubCore& reg, const ShardReport& r, double t_s) {
    if (!started_ && r.shards == shards_) {
        // The step of the first report is the first to collect: 0 at a run's start; for an
        // aggregator started again mid-run, the step the shards hold undecided (they send
        // its report again each second until its cutoff comes).
        started_ = true;
        collecting_ = r.step;
        decided_ = r.step - 1;
    }
    if (r.step == collecting_ && reports_.received(collecting_) == 0) opened_s_ = t_s;
    const ShardReports::Outcome out = reports_.add(r);
    // A report of a step after the one collected waits its turn; steps that are complete
    // close in order (the first two come together, as from the devices to a whole hub).
    while (out == ShardReports::Outcome::kAccepted && reports_.complete(collecting_)) {
        close_step(reg, collecting_, t_s);
        if (reports_.received(collecting_) > 0) opened_s_ = t_s;
    }
    decide_waiting(reg, t_s);
    return out;
}

// The VPP's statistics of `step` from the shards' sums, a shard absent standing in with its
// last report (its devices counted missing), published as a whole hub publishes its own.
void AggregatorPolicy::close_step(HubCore& reg, std::int64_t step, double t_s) {
    CombinedStep c = reports_.close(step);
    for (const ShardReport& r : c.reports) last_[static_cast<std::size_t>(r.shard)] = r;
    HubSums sums{c.sums, c.e_cap, c.devices, c.missing};
    for (const int s : c.absent) {
        const auto& last = last_[static_cast<std::size_t>(s)];
        if (!last) continue;
        sums.sums.add(last->sums);
        sums.e_cap += last->e_cap;
        sums.online += last->devices;
        sums.missing += last->devices;
    }
    if (!c.absent.empty()) {
        ++reg.counters.steps_shards_absent;
        // The first, then one line in a hundred: a dead shard would flood the log.
        if (absent_logged_++ % 100 == 0)
            std::fprintf(stderr,
                         "aggregator: %s: step %lld closed at its deadline without %zu of %d "
                         "shard(s); their last reports stand in, their requests are denied "
                         "(%lld such steps)\n",
                         reg.options.vpp.c_str(), static_cast<long long>(step), c.absent.size(),
                         shards_, static_cast<long long>(reg.counters.steps_shards_absent));
    }
    const pem::FleetStepStats stats = stats_of(sums);
    if (!reg.has_before && step > 0) {
        // Started again mid-run: the step before is its predecessor's, gone with it; this
        // one stands in for it (the report's baseline is a step late, once), and the grid
        // hears the state again that it may have answered already (RemoteVpp::step).
        reg.before = stats;
        reg.has_before = true;
    }
    if (reg.has_before) reg.publish(step, period_, stats, sums.missing);
    reg.before = stats;
    reg.has_before = true;
    closed_ = std::move(c);
    closed_devices_ = sums.online;
    closed_missing_ = sums.missing;
    collecting_ = step + 1;
    if (decided_ >= 0 && step == decided_ + 1) step_ms_.add(1e3 * (t_s - decided_s_));
}

bool AggregatorPolicy::reference(HubCore& reg, std::int64_t step, double p_ref_mw, double t_s) {
    // Sent again by the grid, which heard a state again (see close_step): decided already.
    if (step <= decided_ || (round_ && step == round_->step)) return true;
    if (round_) return false;
    if (step == collecting_ || !started_) {  // the shards' reports are still coming
        waiting_ = std::pair(step, p_ref_mw);
        return true;
    }
    if (step != collecting_ - 1) return false;
    // The in-process coordinator's decision (Coordinator::decide), its requests spread
    // over the shards: the same input, the same rule, the same cutoff.
    const pem::DecisionInput in = pem::period_input(
        reg.options.step_offset + static_cast<std::uint64_t>(step), reg.before, p_ref_mw);
    reg.coordinator.begin_period(in);
    Round r;
    r.step = step;
    r.rule = reg.coordinator.cutoff_rule(in);
    for (const ShardReport& rep : closed_.reports) {
        r.totals.add(rep.totals);
        r.included.push_back(rep.shard);
    }
    period_ = Period{p_ref_mw, in.p_target_mw, count_requests(r.totals), 0};
    search(reg, std::move(r), t_s);
    return true;
}

void AggregatorPolicy::search(HubCore& reg, Round r, double t_s) {
    r.search = pem::find_cutoff_bucket(r.rule, r.totals);
    if (r.search.done) return decide(reg, r, r.search.cutoff, t_s);
    r.entries = BucketRound(shards_, r.step, r.included);
    r.since_s = t_s;
    last_query_ = {query_subject(reg.options.vpp),
                   encode(CutoffQuery{reg.options.vpp, r.step, r.rule.charge, r.search.bucket})};
    outbox_.push_back(last_query_);
    resent_s_ = t_s;
    ++reg.counters.cutoff_queries;
    round_ = std::move(r);
}

ShardReports::Outcome AggregatorPolicy::entries(HubCore& reg, const BucketEntries& e, double t_s) {
    // No query open: an answer to one decided already, or to the query of an aggregator
    // that was started again since.
    if (!round_) return ShardReports::Outcome::kLate;
    // An answer to an earlier query of the step (sent again, or overtaken by a round that
    // left a shard out) is late.
    if (e.step == round_->step &&
        (e.charge != round_->rule.charge || e.bucket != round_->search.bucket))
        return ShardReports::Outcome::kLate;
    const ShardReports::Outcome out = round_->entries.add(e);
    if (out == ShardReports::Outcome::kAccepted && round_->entries.complete()) {
        Round r = std::move(*round_);
        round_.reset();
        decide(reg, r, pem::resolve_cutoff(r.rule, r.search, r.entries.requests()), t_s);
    }
    return out;
}

// Records what the cutoff grants, from the totals and the entries alone, in the
// coordinator's ledger, and sends the cutoff to the shards.
void AggregatorPolicy::decide(HubCore& reg,
                              const Round& r,
                              const pem::GrantCutoff& cutoff,
                              double t_s) {
    const pem::GrantedTotals g =
        pem::granted_totals(r.totals, r.search, cutoff, r.entries.requests());
    reg.coordinator.record_grants(g);
    period_.grants = g.grants();
    reg.counters.requests_decided += period_.requests;
    reg.counters.grants += g.grants();
    reg.counters.denies += period_.requests - g.grants();
    ++reg.counters.periods;
    CutoffDecision d{reg.options.vpp, r.step, cutoff, {}};
    for (int s = 0; s < shards_; ++s)
        if (std::find(r.included.begin(), r.included.end(), s) == r.included.end())
            d.absent.push_back(s);
    last_cutoff_ = {cutoff_subject(reg.options.vpp), encode(d)};
    outbox_.push_back(last_cutoff_);
    decided_ = r.step;
    decided_s_ = t_s;
    resent_s_ = t_s;
}

void AggregatorPolicy::tick(HubCore& reg, double t_s) {
    // At most once per message over NATS: the query of a round, or the last cutoff while
    // the next step's reports have not all come, goes again every second (the shards
    // take a copy twice as once).
    if (t_s - resent_s_ >= kResendS) {
        if (round_)
            outbox_.push_back(last_query_);
        else if (decided_ == collecting_ - 1 && !last_cutoff_.subject.empty())
            outbox_.push_back(last_cutoff_);
        resent_s_ = t_s;
    }
    if (round_ && t_s - round_->since_s >= deadline_) {
        // Round 2 without the shards that did not answer: their requests leave the totals
        // (they will deny them) and the search runs again on the others'.
        Round r = std::move(*round_);
        round_.reset();
        const std::vector<int> missing = r.entries.missing();
        std::erase_if(r.included, [&](int s) {
            return std::find(missing.begin(), missing.end(), s) != missing.end();
        });
        r.totals.clear();
        for (const ShardReport& rep : closed_.reports)
            if (std::find(r.included.begin(), r.included.end(), rep.shard) != r.included.end())
                r.totals.add(rep.totals);
        period_.requests = count_requests(r.totals);
        search(reg, std::move(r), t_s);
        return;
    }
    if (!round_ && reports_.received(collecting_) > 0 && t_s - opened_s_ >= deadline_) {
        close_step(reg, collecting_, t_s);
        decide_waiting(reg, t_s);
    }
}

void AggregatorPolicy::decide_waiting(HubCore& reg, double t_s) {
    if (!waiting_ || waiting_->first != collecting_ - 1) return;
    const auto [step, p_ref] = *waiting_;
    waiting_.reset();
    reference(reg, step, p_ref, t_s);
}

std::vector<BrokerMessage> AggregatorPolicy::take_outbox() {
    std::vector<BrokerMessage> out;
    out.swap(outbox_);
    return out;
}

HubState AggregatorPolicy::state(const HubCore& reg, double t_s) const {
    HubState s;
    s.t_s = t_s;
    s.p_ref_mw = period_.p_ref_mw;
    s.p_target_mw = period_.p_target_mw;
    const pem::FleetStepStats& last = reg.before;  // the step closed last
    s.p_mw = last.p_mw;
    s.p_base_mw = last.p_base_mw;
    s.e_mwh = last.e_mwh;
    s.e_capacity_mwh = last.e_capacity_mwh;
    s.devices = closed_devices_;
    s.devices_online = closed_devices_;
    s.reporting = closed_devices_ - closed_missing_;
    s.charging = last.devices_on;  // devices on, either direction
    s.opted_out = last.opted_out;
    return s;
}

}  // namespace packetgrid::net::detail
