// SPDX-License-Identifier: MIT
#include "packetgrid/pem/coordinator.hpp"

#include <algorithm>
#include <cmath>

#include "packetgrid/pem/step_sums.hpp"

namespace packetgrid::pem {

namespace {
double uw_to_mw(std::int64_t uw) {
    return static_cast<double>(uw) / (1e6 * kFixedPerW);
}
}  // namespace

DecisionInput period_input(std::uint64_t step, const FleetStepStats& before, double p_ref_mw) {
    DecisionInput in;
    in.step = step;
    in.p_measured_mw = before.p_mw;
    in.p_target_mw = before.p_base_mw + p_ref_mw;
    return in;
}

Coordinator::Coordinator(const CoordinatorOptions& options,
                         std::uint64_t seed,
                         int packet_steps,
                         double decision_period_s)
    : options_(options),
      seed_(seed),
      decision_period_s_(decision_period_s),
      ledger_uw_(static_cast<std::size_t>(std::max(packet_steps, 1)), 0) {}

void Coordinator::begin_period(const DecisionInput& in) {
    period_ = in;
    // The ledger slot of this decision holds the grants of one packet length ago: exactly the
    // packets that were on during the period just metered and are off in the next one.
    std::int64_t& slot = ledger_uw_[in.step % ledger_uw_.size()];
    estimate_mw_ = in.p_measured_mw;
    expiring_mw_ = uw_to_mw(slot);
    if (options_.rule == CoordinatorRule::kPredictive) estimate_mw_ -= expiring_mw_;
    slot = 0;
    granted_abs_mw_ = 0.0;
    period_grants_ = 0;
    max_grants_ = options_.max_grants_per_step > 0 ? options_.max_grants_per_step : INT64_MAX;
    max_mw_ = options_.max_ramp_mw_per_s > 0.0 ? options_.max_ramp_mw_per_s * decision_period_s_
                                               : INFINITY;
    charge_cap_mw_ = period_charge_cap_mw();  // once per period, not per request
}

double Coordinator::period_charge_cap_mw() const {
    if (options_.rule != CoordinatorRule::kPredictive || options_.cohort_cap == 0.0) return max_mw_;
    // The target's share of one decision: what each decision grants when the ledger is
    // level. A decision may grant a multiple of it, or replace what expires now if that is
    // more (a cohort from before the cap, or from the burn-in, is kept, not cut).
    const double share_mw =
        std::max(period_.p_target_mw, 0.0) / static_cast<double>(ledger_uw_.size());
    return std::min(max_mw_, std::max(options_.cohort_cap * share_mw, expiring_mw_));
}

double Coordinator::peak_expiry_mw_per_s() const {
    const std::size_t n = ledger_uw_.size();
    const std::size_t w = std::min<std::size_t>(kExpiryWindowSteps, n);
    // Slots of the decisions after the period in progress, in expiry order; a moving sum.
    std::int64_t sum = 0, peak = 0;
    for (std::size_t j = 1; j <= n; ++j) {
        sum += ledger_uw_[(period_.step + j) % n];
        if (j > w) sum -= ledger_uw_[(period_.step + j - w) % n];
        if (j >= w) peak = std::max(peak, sum);
    }
    return uw_to_mw(peak) / (static_cast<double>(w) * decision_period_s_);
}

namespace {
// The rule of one request of power p (MW, signed) against the running estimate.
inline bool rule_grants(CoordinatorRule rule, double estimate, double p, double target) {
    switch (rule) {
        case CoordinatorRule::kThreshold:
            return p > 0 ? estimate + p <= target : estimate + p >= target;
        case CoordinatorRule::kClosestToReference:
        case CoordinatorRule::kPredictive:
            return std::abs(estimate + p - target) < std::abs(estimate - target);
        case CoordinatorRule::kGrantAll:
            return true;
    }
    return false;
}
}  // namespace

bool Coordinator::decide_one(const PacketRequest& request) {
    const double p = request.power_kw * 1e-3;
    const double cap_mw = p > 0.0 ? charge_cap_mw_ : max_mw_;
    const bool grant =
        period_.grant_all ||
        (period_grants_ < max_grants_ && granted_abs_mw_ + std::abs(p) <= cap_mw + 1e-9 &&
         rule_grants(options_.rule, estimate_mw_, p, period_.p_target_mw));
    if (grant) {
        estimate_mw_ += p;
        granted_abs_mw_ += std::abs(p);
        ++period_grants_;
        ledger_uw_[period_.step % ledger_uw_.size()] += request_power_uw(request.power_kw);
    }
    return grant;
}

DecisionResult Coordinator::decide(const DecisionInput& in,
                                   std::span<const PacketRequest> requests,
                                   std::span<std::uint8_t> granted) {
    DecisionResult r;
    if (granted.size() != requests.size() || !std::isfinite(in.p_measured_mw) ||
        !std::isfinite(in.p_target_mw)) {
        r.status = DecisionResult::Status::kBadInput;
        std::fill(granted.begin(), granted.end(), 0);
        return r;
    }
    r.p_expiring_mw = uw_to_mw(ledger_uw_[in.step % ledger_uw_.size()]);
    begin_period(in);

    // The one-holder case of the sharded decision (grant_cutoff.hpp): key the requests,
    // total them by bucket, find the cutoff's bucket, resolve it from that bucket's
    // requests, grant everything before it.
    const PriorityKeys key(seed_, in.step);
    keyed_.resize(requests.size());
    for (std::size_t i = 0; i < requests.size(); ++i) {
        const PacketRequest& q = requests[i];
        keyed_[i] = {key(q.device), q.device, request_power_uw(q.power_kw)};
    }
    totals_.clear();
    for (const KeyedRequest& q : keyed_) totals_.add(q);
    const CutoffRule rule = cutoff_rule(in);
    const CutoffSearch search = find_cutoff_bucket(rule, totals_);
    const GrantCutoff cutoff = resolve_cutoff(rule, search, bucket_requests(keyed_, rule, search));
    return apply_cutoff(cutoff, granted, r);
}

CutoffRule Coordinator::cutoff_rule(const DecisionInput& in) const {
    const bool closest = options_.rule != CoordinatorRule::kThreshold;
    const bool all = in.grant_all || options_.rule == CoordinatorRule::kGrantAll;
    const double gap_mw = in.p_target_mw - estimate_mw_;
    return make_cutoff_rule(closest, gap_mw, options_.max_grants_per_step,
                            gap_mw > 0.0 ? charge_cap_mw_ : max_mw_, all);
}

DecisionResult Coordinator::apply_cutoff(const GrantCutoff& cutoff,
                                         std::span<std::uint8_t> granted,
                                         DecisionResult r) {
    GrantedTotals g;
    for (std::size_t i = 0; i < keyed_.size(); ++i) {
        const KeyedRequest& q = keyed_[i];
        const bool grant = cutoff.grants(q);
        granted[i] = grant ? 1 : 0;
        (q.charge() ? r.charge_requests : r.discharge_requests)++;
        if (grant) {
            g.power_uw += q.power_uw;
            g.abs_power_uw += q.charge() ? q.power_uw : -q.power_uw;
            (q.charge() ? g.charge_grants : g.discharge_grants)++;
        }
    }
    record_grants(g);
    r.requests = static_cast<std::int64_t>(keyed_.size());
    r.charge_grants = g.charge_grants;
    r.discharge_grants = g.discharge_grants;
    r.grants = g.grants();
    r.p_estimate_mw = estimate_mw_;
    return r;
}

void Coordinator::record_grants(const GrantedTotals& g) {
    estimate_mw_ += uw_to_mw(g.power_uw);
    granted_abs_mw_ = uw_to_mw(g.abs_power_uw);
    period_grants_ = g.grants();
    ledger_uw_[period_.step % ledger_uw_.size()] = g.power_uw;
}

}  // namespace packetgrid::pem
