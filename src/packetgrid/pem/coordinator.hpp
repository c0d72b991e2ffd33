// SPDX-License-Identifier: MIT
#pragma once

// Sign convention: powers are consumption-positive MW; a request's power is the signed change
// in fleet power if it is granted (+ charge packet, - discharge packet).

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "packetgrid/core/fields.hpp"
#include "packetgrid/pem/fleet.hpp"
#include "packetgrid/pem/grant_cutoff.hpp"

namespace packetgrid::pem {

/// How the coordinator decides on the requests of one decision period (docs/pem.md, "Coordinator
/// rules").
enum class CoordinatorRule {
    /// Grant while the estimate stays at or below the target (charge) or at or above it
    /// (discharge): error in [-p, 0] at the decision, p the largest packet power.
    kThreshold,
    /// Grant when it brings the estimate closer to the target: |error| <= p/2.
    kClosestToReference,
    /// Closest-to-reference on an estimate that subtracts the packets the coordinator knows
    /// will expire before the next period (its own grants of one packet length ago).
    kPredictive,
    /// Grant everything: the uncoordinated fleet (used for burn-in and baselines).
    kGrantAll,
};

/// The rules by name (scenario files, summary.json).
inline constexpr std::pair<CoordinatorRule, const char*> kCoordinatorRuleNames[] = {
    {CoordinatorRule::kThreshold, "threshold"},
    {CoordinatorRule::kClosestToReference, "closest"},
    {CoordinatorRule::kPredictive, "predictive"},
    {CoordinatorRule::kGrantAll, "grant_all"},
};
inline const char* to_string(CoordinatorRule rule) {
    return core::enum_name<CoordinatorRule>(kCoordinatorRuleNames, rule);
}

struct CoordinatorOptions {
    CoordinatorRule rule = CoordinatorRule::kPredictive;
    /// Cap on the number of grants per decision, 0 for none.
    std::int64_t max_grants_per_step = 0;
    /// Cap on the power granted per decision, MW per second of decision period (a ramp
    /// limit on the fleet's response), 0 for none.
    double max_ramp_mw_per_s = 0.0;
    /// Predictive rule: the most charge power one decision grants, as a multiple of the
    /// target's share of one decision (P_target / packets' length in decisions); 0 for no
    /// cap. Packets granted together expire together one packet length later, when only the
    /// requests arriving then can replace them; a decision that grants far more than the
    /// target's share builds a cohort the fleet cannot replace once its arrivals slow
    /// (docs/pem.md, "Packet cohorts"). Replacing what expires at the decision is always
    /// allowed. 1.7 answers a step of the paper's fleet in about 70 s (instead of 28 s) and
    /// leaves no cohort behind.
    double cohort_cap = 1.7;

    template <class V>
    void visit(V& v) {
        v("rule", rule, {"", "decision rule"},
          core::EnumNames<CoordinatorRule>(kCoordinatorRuleNames));
        v("max_grants_per_step", max_grants_per_step, {"", "cap on grants per decision (0: none)"});
        v("max_ramp_mw_per_s", max_ramp_mw_per_s,
          {"MW/s", "cap on power granted per decision per second of period (0: none)"});
        v("cohort_cap", cohort_cap,
          {"",
           "predictive: charge granted per decision, multiple of the target's share (0: none)"});
        PG_RULE(v, max_grants_per_step, max_grants_per_step >= 0);
        PG_RULE(v, cohort_cap, cohort_cap == 0.0 || (cohort_cap >= 1.0 && cohort_cap <= 1e3));
        PG_RULE(v, max_ramp_mw_per_s, max_ramp_mw_per_s >= 0.0 && max_ramp_mw_per_s < 1e6);
    }
    bool is_valid(core::Refusal* why = nullptr) const { return core::check_rules(*this, why); }
};

/// What the coordinator knows at one decision.
struct DecisionInput {
    std::uint64_t step = 0;      ///< decision index (orders the coordinator's random draws)
    double p_measured_mw = 0.0;  ///< metered fleet power over the period just ended
    double p_target_mw = 0.0;    ///< P_base + P_ref for the next period
    /// Grant every request this period whatever the rule (the uncoordinated burn-in); the
    /// grants still enter the expiry ledger, so the predictive rule starts informed.
    bool grant_all = false;
};

/// The coordinator's input for the period after the step whose statistics are `before`:
/// the power metered over that step, and the target P_base + P_ref built on the baseline
/// forecast the step reported. `step` is the decision's index from the start of the fleet's
/// clock. The in-process VPP and both of the VPP server's hub policies build it here.
DecisionInput period_input(std::uint64_t step, const FleetStepStats& before, double p_ref_mw);

/// Result of one decision; never an exception (a hot path).
struct DecisionResult {
    enum class Status { kOk, kBadInput };
    Status status = Status::kOk;
    std::int64_t requests = 0, grants = 0;
    std::int64_t charge_requests = 0, charge_grants = 0;
    std::int64_t discharge_requests = 0, discharge_grants = 0;
    double p_expiring_mw = 0.0;  ///< power the coordinator expects to expire (predictive)
    double p_estimate_mw = 0.0;  ///< its estimate of next period's power after the grants
};

/// The VPP coordinator: grants or denies packet requests so that the fleet's power tracks a
/// target. The same object serves an in-process fleet and, later, requests arriving over the
/// network; it sees only aggregate power and the requests, never device states.
class Coordinator {
  public:
    /// `packet_steps` is the packet length in decision periods (for the expiry ledger);
    /// `decision_period_s` converts the ramp cap into MW per decision.
    Coordinator(const CoordinatorOptions& options,
                std::uint64_t seed,
                int packet_steps,
                double decision_period_s);

    /// Decides on `requests` (in any order) and writes granted[i] = 1 or 0. The rule grants
    /// in the order of the requests' priority keys (grant_cutoff.hpp), so the result depends
    /// on the set of requests only, not on their order or on how a sharded server splits
    /// them. `granted` must have requests.size() entries.
    DecisionResult decide(const DecisionInput& in,
                          std::span<const PacketRequest> requests,
                          std::span<std::uint8_t> granted);

    /// Online use (a live server deciding each request as it arrives): begin_period() starts
    /// a decision period from the metered power and the target, as decide() does, and
    /// decide_one() then decides requests in arrival order against the running estimate,
    /// with the same rule and caps (arrival order, not key order: a single-process mode).
    void begin_period(const DecisionInput& in);
    bool decide_one(const PacketRequest& request);
    /// The running estimate of the period's power after the grants so far, MW.
    double estimate_mw() const { return estimate_mw_; }

    const CoordinatorOptions& options() const { return options_; }

    /// After begin_period(), the rule decide() runs the cutoff search with (and an
    /// aggregator of shards will): the gap from the running estimate to the target, the
    /// caps, grant-all.
    CutoffRule cutoff_rule(const DecisionInput& in) const;

    /// The most charge power that expiring packets of the coordinator's own grants take off
    /// the fleet per second over the coming packet length (the largest mean over any
    /// kExpiryWindowSteps decisions of the ledger), MW/s, >= 0. The sustainable ramp of the
    /// fleet's report subtracts it from the expected request arrivals (fleet_report).
    double peak_expiry_mw_per_s() const;
    /// Decisions in the moving mean of peak_expiry_mw_per_s (30 s at the paper's 2 s step).
    static constexpr int kExpiryWindowSteps = 15;

    /// After begin_period(), what an aggregator of shards granted (granted_totals): the
    /// running estimate, the caps' use and the expiry ledger take it as decide() does.
    void record_grants(const GrantedTotals& granted);

  private:
    double period_charge_cap_mw() const;
    DecisionResult apply_cutoff(const GrantCutoff& cutoff,
                                std::span<std::uint8_t> granted,
                                DecisionResult r);

    CoordinatorOptions options_;
    std::uint64_t seed_;
    double decision_period_s_;
    // Signed power granted at each of the last packet_steps decisions, uW (integers, so a
    // sum over shards is exact).
    std::vector<std::int64_t> ledger_uw_;
    std::vector<KeyedRequest> keyed_;
    BucketTotals totals_;
    // The period in progress.
    DecisionInput period_;
    double estimate_mw_ = 0.0;
    double expiring_mw_ = 0.0;  // the ledger's slot of the period, before its grants
    double granted_abs_mw_ = 0.0;
    std::int64_t period_grants_ = 0;
    std::int64_t max_grants_ = 0;  // the caps, per period
    double max_mw_ = 0.0;
    double charge_cap_mw_ = 0.0;  // the charge a period may grant (period_charge_cap_mw)
};

}  // namespace packetgrid::pem
