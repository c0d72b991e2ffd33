// SPDX-License-Identifier: MIT
#pragma once

// The energy-aware MPC of the paper's Eq. (1) (docs/mpc.md).
//
// Over a horizon of M steps of T_s it chooses the set-points of one area's generators and the
// charge and discharge powers of its VPPs to minimize sum_l sum_i c_i (P_G,i[l] - P_G,i^r)^2
// (Eq. 1a) subject to the area's power balance with the interchange held at schedule (1b),
// line limits (1c-1d), generator limits and ramps (1e-1f), VPP power limits and ramps
// (1g-1j), and SoC dynamics and bounds (1k-1l). The network is PTDF-condensed: the only
// decisions are the generator and VPP powers, and a line's flow is the base flow of the
// forecast injections plus the PTDF columns of the decisions. Line limits enter lazily: a
// solve carries the (step, line) pairs that bound the last plan, shifted one step; after it
// every flow is screened and violated pairs are added and the QP solved again.
//
// Balance, line limits and SoC bounds are soft, with exact-penalty slacks (linear cost far
// above any marginal cost of the plan), so every QP is feasible and an impossible request
// shows up as slack, never as a hung solver. A small regularization eps_j (P_ch^2 + P_dis^2)
// makes the optimum unique and splits a demand over VPPs in proportion to their ratings; a
// small linear cost on P_ch + P_dis keeps a lossy VPP from charging and discharging at once.
//
// Units inside the QP: per unit on 100 MVA and pu h, so that the KKT matrix is well scaled.

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "packetgrid/control/qp.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/grid/case.hpp"
#include "packetgrid/grid/power_flow.hpp"

namespace packetgrid::control {

struct MpcOptions {
    /// T_s: the MPC's sample time, seconds (the paper's minute-by-minute dispatch).
    double sample_s = 60.0;
    /// M: steps in the horizon. With a quadratic deviation cost and a flat forecast the MPC
    /// holds an energy-limited VPP at full power until its remaining energy lasts one horizon
    /// (M T_s), then steps it down; docs/mpc.md shows how that sets the turn-down time.
    int horizon_steps = 60;
    QpBackend backend = QpBackend::kInteriorPoint;
    /// Exact-penalty prices of the slacks, $/h per MW (or MWh) per step. They must exceed
    /// any marginal cost of the plan (2 c_G |dP| is below 10 $/h per MW here).
    double balance_penalty_per_mw = 1000.0;
    double line_penalty_per_mw = 1000.0;
    double soc_penalty_per_mwh = 1000.0;
    /// eps of the VPP regularization eps / rating_j (P_ch^2 + P_dis^2), $/h per MW^2 times
    /// MW of rating: tiny against the generators' costs, so it only breaks ties.
    double vpp_regularization = 1e-5;
    /// Linear cost on P_ch + P_dis, $/h per MW.
    double throughput_cost_per_mw = 1e-3;
    /// Line screening: a (step, line) pair whose flow is within this fraction of its rating
    /// joins the set, so that extra rounds stay rare.
    double lazy_margin = 0.02;
    int max_lazy_rounds = 5;
    /// false: every (step, line) row from the start (the full-PTDF fallback).
    bool lazy_lines = true;
    /// When our interior-point method fails on a QP, solve that QP again with Ipopt before
    /// giving up on the solve (counted in MpcPlan::retried). Our method's known weak spot:
    /// its normal equations lose the P_ch / P_dis split when a VPP's net ramp row is tight
    /// to ~1e-15 (docs/mpc.md).
    bool retry_with_ipopt = true;
    QpSettings qp;

    template <class V>
    void visit(V& v) {
        v("sample_s", sample_s, {"s", "T_s, a whole number of grid steps"});
        v("horizon_steps", horizon_steps, {"", "M, steps in the horizon"});
        v("backend", backend, {"", "QP solver"}, core::EnumNames<QpBackend>(kQpBackendNames));
        v("balance_penalty_per_mw", balance_penalty_per_mw, {"$/h per MW", "balance slack price"});
        v("line_penalty_per_mw", line_penalty_per_mw, {"$/h per MW", "line slack price"});
        v("soc_penalty_per_mwh", soc_penalty_per_mwh, {"$/h per MWh", "SoC slack price"});
        v("vpp_regularization", vpp_regularization,
          {"$/h per MW^2 x MW", "eps of eps / rating (P_ch^2 + P_dis^2)"});
        v("throughput_cost_per_mw", throughput_cost_per_mw,
          {"$/h per MW", "linear cost on P_ch + P_dis"});
        v("lazy_margin", lazy_margin, {"", "line screening margin, fraction of the rating"});
        v("max_lazy_rounds", max_lazy_rounds, {"", "line screening rounds at most"});
        v("lazy_lines", lazy_lines, {"", "add line rows lazily (false: every row)"});
        v("retry_with_ipopt", retry_with_ipopt, {"", "solve a QP ours fails again with Ipopt"});
        qp.visit(v);
        PG_RULE(v, sample_s, sample_s > 0.0 && sample_s <= 3600.0);
        PG_RULE(v, horizon_steps, horizon_steps >= 1 && horizon_steps <= 10000);
        // Weights beyond 1e9 leave the QP's matrix too ill-conditioned to factor.
        PG_RULE(v, balance_penalty_per_mw,
                balance_penalty_per_mw > 0.0 && balance_penalty_per_mw <= 1e9);
        PG_RULE(v, line_penalty_per_mw, line_penalty_per_mw > 0.0 && line_penalty_per_mw <= 1e9);
        PG_RULE(v, soc_penalty_per_mwh, soc_penalty_per_mwh > 0.0 && soc_penalty_per_mwh <= 1e9);
        PG_RULE(v, vpp_regularization, vpp_regularization > 0.0 && vpp_regularization <= 1e9);
        PG_RULE(v, throughput_cost_per_mw,
                throughput_cost_per_mw >= 0.0 && throughput_cost_per_mw <= 1e9);
        PG_RULE(v, lazy_margin, lazy_margin >= 0.0 && lazy_margin < 1.0);
        PG_RULE(v, max_lazy_rounds, max_lazy_rounds >= 1);
    }
    bool is_valid(core::Refusal* why = nullptr) const { return core::check_rules(*this, why); }
};

/// A generator the MPC dispatches.
struct MpcGenerator {
    std::string name;
    int bus = 0;  ///< bus row in the case
    double p_min_mw = 0.0, p_max_mw = 0.0;
    /// R_G: MW/min; 0 = no ramp limit.
    double ramp_mw_per_min = 0.0;
    /// c_G of Eq. (1a), $/h per MW^2.
    double cost_per_mw2 = 0.0;

    bool is_valid(core::Refusal* why = nullptr) const;
};

/// A VPP the MPC dispatches: its static data (the rest it reports every period).
struct MpcVpp {
    std::string name;
    std::vector<int> buses;  ///< bus rows; its power is spread evenly over them
    double eta_ch = 1.0, eta_dis = 1.0;
    /// Registered power, MW (battery rating, fleet offer): scales the regularization.
    double rating_mw = 1.0;

    bool is_valid(core::Refusal* why = nullptr) const;
};

/// The network as the MPC sees it: PTDF and ratings of the whole case, and the area it
/// controls.
struct MpcNetwork {
    Eigen::MatrixXd ptdf;           ///< nbranch x nbus, REF bus as slack
    std::vector<double> rating_mw;  ///< per branch; 0 = unlimited (or out of service)
    std::vector<bool> bus_in_area;  ///< buses of the controlled area
    grid::DcModel dc;               ///< for the B-theta oracle
    int ref_bus = 0;
};
MpcNetwork make_mpc_network(const grid::Case& c, int area_number);

/// What a VPP reports at a solve (pem::VirtualBatteryReport's fields, in MW and MWh).
struct MpcVppState {
    double e_mwh = 0.0, e_min_mwh = 0.0, e_max_mwh = 0.0;
    double p_mw = 0.0;  ///< its regulation power now, consumption-positive (P_ch - P_dis)
    double p_ch_max_mw = 0.0, p_dis_max_mw = 0.0;
    double ramp_ch_mw_per_s = 0.0, ramp_dis_mw_per_s = 0.0;
};

struct MpcInput {
    std::vector<double> gen_p_mw;         ///< present set-points
    std::vector<double> gen_schedule_mw;  ///< P_G^r (flat over the horizon)
    std::vector<MpcVppState> vpps;
    /// Forecast net injection per bus (MW, generation-positive) of everything the MPC does
    /// not dispatch (loads, renewables, the VPPs' baselines, the other area's machines' part
    /// is taken by the REF bus), one vector per step, or one for a flat forecast.
    std::vector<Eigen::VectorXd> bus_injection_mw;
    /// Scheduled net export of the area, MW.
    double area_export_mw = 0.0;
};

struct MpcPlan {
    QpStatus status = QpStatus::kNumericalError;
    std::vector<std::vector<double>> gen_p_mw;  ///< [step][generator]
    std::vector<std::vector<double>> vpp_p_mw;  ///< [step][vpp], P_ch - P_dis
    std::vector<std::vector<double>> vpp_ch_mw, vpp_dis_mw, vpp_e_mwh;
    /// VPPs left out of this solve (a report that is not finite or breaks a rule), with why.
    std::vector<std::string> dropped;
    std::vector<bool> vpp_active;
    double objective = 0.0;
    /// Largest slack used: balance (MW), line (MW), SoC (MWh). Nonzero means the request
    /// could not be met within the hard limits (ramps, power limits).
    double balance_slack_mw = 0.0, line_slack_mw = 0.0, soc_slack_mwh = 0.0;
    int lazy_rounds = 0;
    int line_rows = 0;  ///< (step, line) pairs in the final QP
    int iterations = 0;
    double solve_ms = 0.0;
    /// Rounds whose QP our method failed and Ipopt solved.
    int retried = 0;

    bool ok() const { return status == QpStatus::kSolved; }
};

class MpcController {
  public:
    /// Throws core::ConfigError for invalid options, generators or VPPs (naming which).
    MpcController(MpcNetwork network,
                  std::vector<MpcGenerator> generators,
                  std::vector<MpcVpp> vpps,
                  MpcOptions options);
    ~MpcController();
    MpcController(MpcController&&) noexcept;

    /// One receding-horizon solve. Never throws on the input's values: a VPP whose report is
    /// not usable is dropped (listed in the plan), a failed QP is a status.
    MpcPlan solve(const MpcInput& input);

    /// The QP of the last round of the last solve (its PTDF form).
    const QpProblem& last_qp() const;
    /// The same problem in the B-theta form of Eq. (1b-1c), with bus angles as variables and
    /// every line limited: the test oracle for the PTDF condensation. Its objective at the
    /// optimum equals the PTDF form's.
    QpProblem b_theta_qp(const MpcInput& input) const;

    const MpcOptions& options() const;
    const std::vector<MpcGenerator>& generators() const;
    const std::vector<MpcVpp>& vpps() const;
    /// Layout of the PTDF-form variables: index of generator g / VPP j's ch, dis, e at step t.
    int gen_var(int t, int g) const;
    int vpp_var(int t, int j, int k) const;  ///< k = 0 ch, 1 dis, 2 e

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace packetgrid::control
