// SPDX-License-Identifier: MIT
#pragma once

// The engine's side of one VPP: the only place where the VPP's report becomes what the grid
// and the controllers consume, and where their commands become the VPP's reference.
//
// Signs (docs/design.md, "Signs"), written here once:
//   * a VPP works consumption-positive: its report's p_mw is regulation power (P - P_base,
//     > 0 charges) and its reference P_ref is regulation power too;
//   * the grid takes every injection generation-positive: a VPP injects -P;
//   * AGC shares are generation-positive deviations: a share s asks the VPP for P_ref = -s,
//     and the VPP's range as a participant is [-P_ch,max, +P_dis,max] around -p_mw;
//   * the MPC plans P_ch - P_dis, the VPP's own sign, so its plan is the reference as is;
//     a fleet's baseline belongs to the load forecast (-P_base at its buses).

#include <Eigen/Dense>
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "packetgrid/control/agc.hpp"
#include "packetgrid/control/mpc.hpp"
#include "packetgrid/core/sim_time.hpp"
#include "packetgrid/grid/dynamics.hpp"
#include "packetgrid/pem/vpp.hpp"
#include "packetgrid/sim/class_metrics.hpp"
#include "packetgrid/sim/reference_signal.hpp"
#include "packetgrid/sim/scenario.hpp"
#include "packetgrid/sim/vpp_metrics.hpp"

namespace packetgrid::sim::detail {

class VppPort {
  public:
    /// `vpp` is what runs it (in-process, or over the network); `tick` the engine's base
    /// step, of which the VPP's period must be a whole number. Throws ConfigError otherwise.
    VppPort(const VppSpec& spec,
            std::unique_ptr<pem::Vpp> vpp,
            std::uint64_t seed,
            core::SimTime tick);

    const VppSpec& spec() const { return *spec_; }
    const std::string& name() const { return spec_->name; }
    pem::Vpp& vpp() { return *vpp_; }
    std::int64_t devices() const { return vpp_->devices(); }
    const pem::VirtualBatteryReport& report() const { return vpp_->report(); }
    /// Base steps per VPP period.
    std::int64_t period_ticks() const { return period_ticks_; }
    const VppMetrics& metrics() const { return metrics_; }
    /// Its figures by kind of device, once burnt in, when its fleet runs here and holds heat
    /// pumps or EV chargers (else null), and the period's breakdown behind them.
    const DeviceClassMetrics* class_metrics() const {
        return class_metrics_ ? &*class_metrics_ : nullptr;
    }
    const pem::ClassBreakdown* classes() const { return classes_ ? &*classes_ : nullptr; }

    // ---- commands to the VPP ----
    /// A reference in the VPP's own sign (consumption-positive regulation power): the MPC's
    /// plan, an operator's, or 0 when no controller drives it.
    void set_reference_mw(double p_ref_mw) { p_ref_mw_ = p_ref_mw; }
    /// An AGC share (generation-positive): P_ref = -share.
    void follow_agc_share(double share_mw) { p_ref_mw_ = -share_mw; }
    double reference_mw() const { return p_ref_mw_; }

    // ---- the VPP's report, as its consumers see it ----
    /// As an AGC participant: its deviation now and its range, generation-positive. The
    /// ramp is the faster of its two ramp limits.
    control::ParticipantState agc_state() const;
    /// As the MPC's VPP: energy within [0, capacity] and power limits, planned up to
    /// `fleet_limit_fraction` of a PEM fleet's reported limits (a battery's in full).
    control::MpcVppState mpc_state(double fleet_limit_fraction) const;
    /// Its static data for the MPC (buses as case rows; a battery's efficiencies; a PEM
    /// fleet maps onto Eq. (1) with efficiency 1 and its offer as rating).
    control::MpcVpp mpc_vpp(const grid::Case& c) const;
    /// Subtracts its baseline from a forecast of bus injections (MW, generation-positive).
    void add_baseline(Eigen::VectorXd& bus_injection_mw, const grid::Case& c) const;

    // ---- stepping ----
    /// Connects it to the grid as a named injection (its buses must exist in the case).
    void connect(grid::GridModel& g);
    /// Brings it to t = 0 and puts its power on the grid (if connected). `stop` (may be null)
    /// set during the burn-in throws core::Interrupted.
    void burn_in(grid::GridModel* g,
                 bool progress,
                 const std::string& run_name,
                 const std::atomic<bool>* stop = nullptr);
    /// One of its periods from t_s: on a grid it follows its reference, alone its own signal.
    void step(double t_s, grid::GridModel* g);

  private:
    const VppSpec* spec_;
    std::unique_ptr<pem::Vpp> vpp_;
    ReferenceSignal signal_;
    VppMetrics metrics_;
    std::optional<DeviceClassMetrics> class_metrics_;
    std::optional<pem::ClassBreakdown> classes_;  // kept only while class_metrics_ is
    std::int64_t period_ticks_ = 1;
    int injection_ = -1;
    double p_ref_mw_ = 0.0;
};

}  // namespace packetgrid::sim::detail
