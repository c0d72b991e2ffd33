// SPDX-License-Identifier: MIT
#pragma once

// Sign convention: consumption-positive MW; the reference is regulation power (P_ref > 0
// asks the fleet to consume more than its baseline).

#include <cstdint>
#include <string>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/pem/coordinator.hpp"
#include "packetgrid/pem/fleet.hpp"
#include "packetgrid/pem/vpp.hpp"

namespace packetgrid::pem {

/// How a fleet's burn-in runs (FleetVppOptions::burn_in).
enum class BurnInMode {
    /// The VPP's own rule tracking its baseline (P_ref = 0): the state of a fleet in service.
    kCoordinated,
    /// Every request granted: the uncoordinated fleet.
    kUncoordinated,
};
inline constexpr std::pair<BurnInMode, const char*> kBurnInModeNames[] = {
    {BurnInMode::kCoordinated, "coordinated"},
    {BurnInMode::kUncoordinated, "uncoordinated"},
};

struct FleetVppOptions {
    FleetOptions fleet;
    CoordinatorOptions coordinator;
    /// Registered regulation capacity, MW: reported limits never exceed it (docs/design.md,
    /// "The PEM fleet as a virtual battery"). 0 means no offer cap (the fleet's physical limits are
    /// reported).
    double offer_mw = 0.0;
    /// An uncoordinated PEM fleet with MTTR = packet length climbs to z ~ 0.9, where requests
    /// are rare and many devices sit opted out (docs/pem.md), so coordinated is the default.
    BurnInMode burn_in = BurnInMode::kCoordinated;

    /// The keys of a fleet VPP's own table (its fleet's keys are FleetOptions').
    template <class V>
    void visit(V& v) {
        v("offer_mw", offer_mw, {"MW", "registered regulation capacity (0: no cap)"});
        v("burn_in_mode", burn_in, {"", "how the burn-in runs"},
          core::EnumNames<BurnInMode>(kBurnInModeNames));
        PG_RULE(v, offer_mw, offer_mw >= 0.0 && offer_mw < 1e6);
    }
    bool is_valid(core::Refusal* why = nullptr) const {
        return core::check_rules(*this, why) && fleet.is_valid(why) && coordinator.is_valid(why);
    }
};

/// The virtual-battery report of one period from the fleet's statistics before and after
/// it: the target was built on the baseline `before.p_base_mw`; limits are capped at the
/// offer (0: none). `peak_expiry_mw_per_s` is the coordinator's outlook on its ledger
/// (Coordinator::peak_expiry_mw_per_s): the charge ramp reported is what the expected request
/// arrivals add on top of replacing it (docs/pem.md, "Packet cohorts"). The in-process VPP and
/// the VPP server both report through it.
VirtualBatteryReport fleet_report(const FleetStepStats& before,
                                  const FleetStepStats& after,
                                  double p_ref_mw,
                                  double offer_mw,
                                  std::int64_t requests,
                                  std::int64_t grants,
                                  double peak_expiry_mw_per_s);

/// One device step of a fleet behind a coordinator under reference `p_ref_mw`: the pending
/// requests decided against P_base + P_ref (every one granted with `grant_all`), the granted
/// packets started, the step simulated; returns its report. `granted` is scratch space.
/// FleetVpp's step and burn-in; the emulator burns its devices in with it before a server's
/// coordinator takes over.
VirtualBatteryReport step_fleet(Fleet& fleet,
                                Coordinator& coordinator,
                                double p_ref_mw,
                                bool grant_all,
                                double offer_mw,
                                std::vector<std::uint8_t>& granted);

/// The burn-in of `fleet` behind `coordinator` up to `steps_done` device steps (at most the
/// burn-in's length; FleetOptions::burn_in_h, BurnInMode), the last step's report in
/// `last` when one was run.
void burn_in_fleet(Fleet& fleet,
                   Coordinator& coordinator,
                   const FleetVppOptions& options,
                   std::int64_t steps_done,
                   VirtualBatteryReport* last = nullptr);

/// A PEM fleet behind its coordinator, in one process: the VPP tracks
/// P_target = P_base + P_ref and reports its virtual battery.
class FleetVpp final : public Vpp {
  public:
    FleetVpp(const FleetVppOptions& options, std::uint64_t seed, core::ThreadPool* pool);

    /// Simulates the fleet up to t = 0 (FleetOptions::burn_in_h, FleetVppOptions::burn_in),
    /// an hour of device steps at a time so that `stop` is heard within it.
    void burn_in(const std::atomic<bool>* stop = nullptr) override;
    /// One device step under reference p_ref_mw: decide on pending requests against the
    /// target, start the granted packets, simulate the step. Returns the report of that step.
    const VirtualBatteryReport& step(double p_ref_mw) override;

    const VirtualBatteryReport& report() const override { return report_; }
    double period_s() const override { return options_.fleet.device_step_s; }
    std::int64_t devices() const override { return static_cast<std::int64_t>(fleet_.size()); }
    std::optional<ClassBreakdown> classes() const override;
    const Fleet& fleet() const { return fleet_; }
    const FleetVppOptions& options() const { return options_; }
    /// The coordinator, with its memory of past grants (a lockstep server starts from a copy
    /// taken after the same burn-in).
    const Coordinator& coordinator() const { return coordinator_; }

  private:
    FleetVppOptions options_;
    Fleet fleet_;
    Coordinator coordinator_;
    VirtualBatteryReport report_;
    std::vector<std::uint8_t> granted_;
};

}  // namespace packetgrid::pem
