// SPDX-License-Identifier: MIT
#include "packetgrid/pem/coordinator.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "packetgrid/core/rng.hpp"

namespace packetgrid::pem {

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
      ledger_mw_(static_cast<std::size_t>(std::max(packet_steps, 1)), 0.0) {}

void Coordinator::begin_period(const DecisionInput& in) {
    period_ = in;
    // The ledger slot of this decision holds the grants of one packet length ago: exactly the
    // packets that were on during the period just metered and are off in the next one.
    double& slot = ledger_mw_[in.step % ledger_mw_.size()];
    estimate_mw_ = in.p_measured_mw;
    if (options_.rule == CoordinatorRule::kPredictive) estimate_mw_ -= slot;
    slot = 0.0;
    granted_abs_mw_ = 0.0;
    period_grants_ = 0;
    max_grants_ = options_.max_grants_per_step > 0 ? options_.max_grants_per_step : INT64_MAX;
    max_mw_ = options_.max_ramp_mw_per_s > 0.0 ? options_.max_ramp_mw_per_s * decision_period_s_
                                               : INFINITY;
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
    const bool grant =
        period_.grant_all ||
        (period_grants_ < max_grants_ && granted_abs_mw_ + std::abs(p) <= max_mw_ + 1e-9 &&
         rule_grants(options_.rule, estimate_mw_, p, period_.p_target_mw));
    if (grant) {
        estimate_mw_ += p;
        granted_abs_mw_ += std::abs(p);
        ++period_grants_;
        ledger_mw_[period_.step % ledger_mw_.size()] += p;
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
    r.p_expiring_mw = ledger_mw_[in.step % ledger_mw_.size()];
    begin_period(in);

    const auto n = static_cast<std::uint32_t>(requests.size());
    order_.resize(n);
    std::iota(order_.begin(), order_.end(), 0u);
    // Sort by device so the visit order is a function of the request set, not its arrival
    // order (the fleet already emits them sorted; network arrivals are not).
    if (!std::is_sorted(order_.begin(), order_.end(), [&](std::uint32_t a, std::uint32_t b) {
            return requests[a].device < requests[b].device;
        })) {
        std::sort(order_.begin(), order_.end(), [&](std::uint32_t a, std::uint32_t b) {
            return requests[a].device < requests[b].device;
        });
    }
    core::RandomStream rng(seed_, 0, in.step, core::RngPurpose::kCoordinator);
    for (std::uint32_t i = n; i > 1; --i) std::swap(order_[i - 1], order_[rng.below(i)]);

    // decide_one's steps on locals: this loop is the hot path (docs/benchmarks.md).
    const CoordinatorRule rule = in.grant_all ? CoordinatorRule::kGrantAll : options_.rule;
    double estimate = estimate_mw_, granted_mw = 0.0, granted_abs_mw = 0.0;
    std::int64_t grants = 0;
    for (std::uint32_t k : order_) {
        const double p = requests[k].power_kw * 1e-3;
        const bool grant = in.grant_all || (grants < max_grants_ &&
                                            granted_abs_mw + std::abs(p) <= max_mw_ + 1e-9 &&
                                            rule_grants(rule, estimate, p, in.p_target_mw));
        granted[k] = grant ? 1 : 0;
        (p > 0 ? r.charge_requests : r.discharge_requests)++;
        if (grant) {
            estimate += p;
            granted_mw += p;
            granted_abs_mw += std::abs(p);
            ++grants;
            (p > 0 ? r.charge_grants : r.discharge_grants)++;
        }
    }
    estimate_mw_ = estimate;
    granted_abs_mw_ = granted_abs_mw;
    period_grants_ = grants;
    ledger_mw_[in.step % ledger_mw_.size()] = granted_mw;
    r.requests = n;
    r.grants = period_grants_;
    r.p_estimate_mw = estimate_mw_;
    return r;
}

}  // namespace packetgrid::pem
