// SPDX-License-Identifier: MIT
#pragma once

// Sign convention: consumption-positive MW (p > 0 charges).

#include <string>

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

    bool is_valid(std::string* why) const;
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
