// SPDX-License-Identifier: MIT
#pragma once

// Sign convention: consumption-positive MW (p > 0 charges).

#include <cmath>
#include <string>

#include "packetgrid/core/fields.hpp"
#include "packetgrid/pem/vpp.hpp"

namespace packetgrid::pem {

struct GridBatteryOptions {
    /// Power rating for charge and discharge, MW.
    double power_mw = 50.0;
    /// Energy capacity, MWh.
    double capacity_mwh = 45.0;
    /// SoC band (fractions of capacity) and start.
    double soc_min = 0.0;
    double soc_max = 1.0;
    double soc_initial = 0.5;
    /// Charge and discharge efficiencies (the paper's eta_ch, eta_dis).
    double eta_ch = 0.95;
    double eta_dis = 0.95;
    /// How fast the converter follows its reference, MW/s (the paper's R_ch, R_dis).
    double ramp_mw_per_s = 5.0;
    /// The step it is simulated with, s (the engine sets the grid step).
    double step_s = 0.01;

    template <class V>
    void visit(V& v) {
        v("power_mw", power_mw, {"MW", "charge and discharge rating"});
        v("capacity_mwh", capacity_mwh, {"MWh", "energy capacity"});
        v("soc_min", soc_min, {"", "SoC band floor"});
        v("soc_max", soc_max, {"", "SoC band ceiling"});
        v("soc_initial", soc_initial, {"", "SoC at t = 0"});
        v("eta_ch", eta_ch, {"", "charge efficiency"});
        v("eta_dis", eta_dis, {"", "discharge efficiency"});
        v("ramp_mw_per_s", ramp_mw_per_s, {"MW/s", "converter ramp rate"});
        // Bounded far above any battery built, so that no product of them overflows.
        PG_RULE(v, power_mw, power_mw > 0.0 && power_mw <= 1e5);
        PG_RULE(v, capacity_mwh, capacity_mwh > 0.0 && capacity_mwh <= 1e7);
        PG_RULE(v, soc_min, soc_min >= 0.0 && soc_min < soc_max);
        PG_RULE(v, soc_max, soc_max <= 1.0);
        PG_RULE(v, soc_initial, soc_initial >= soc_min && soc_initial <= soc_max);
        PG_RULE(v, eta_ch, eta_ch > 0.0 && eta_ch <= 1.0);
        PG_RULE(v, eta_dis, eta_dis > 0.0 && eta_dis <= 1.0);
        PG_RULE(v, ramp_mw_per_s, ramp_mw_per_s > 0.0 && ramp_mw_per_s <= 1e6);
    }
    bool is_valid(core::Refusal* why = nullptr) const;
};

/// The grid-scale battery as a VPP: ramp-limited power tracking, SoC integration with
/// efficiencies (the paper's S[l+1] = S[l] + T_s (eta_ch P_ch - P_dis / eta_dis)) and hard
/// saturation at the band edges. A step that would overfill charges exactly to the edge, so
/// the saturation time does not depend on the step.
class GridBatteryVpp final : public Vpp {
  public:
    explicit GridBatteryVpp(const GridBatteryOptions& options);

    double period_s() const override { return options_.step_s; }
    const VirtualBatteryReport& step(double p_ref_mw) override;
    const VirtualBatteryReport& report() const override { return report_; }
    std::int64_t devices() const override { return 1; }

  private:
    void fill_report();

    GridBatteryOptions options_;
    double p_mw_ = 0.0;
    double e_mwh_ = 0.0;  ///< stored energy above soc_min
    VirtualBatteryReport report_;
};

}  // namespace packetgrid::pem
