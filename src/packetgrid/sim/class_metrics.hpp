// SPDX-License-Identifier: MIT
#pragma once

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>

#include "packetgrid/pem/fleet.hpp"

namespace packetgrid::sim {

/// The figures of each kind of device in a fleet VPP, accumulated one period at a time
/// from t = 0 (summary.json's `vpp.<name>.classes`; docs/scenario.md, "Outputs"). The VPP
/// follows one reference, so tracking is the VPP's; per class it is how far the class's
/// power moved from its own baseline (its share of the regulation), and its quality of
/// service.
class DeviceClassMetrics {
  public:
    /// Starts from the fleet's state at t = 0 (after its burn-in).
    explicit DeviceClassMetrics(const pem::ClassBreakdown& fleet);
    /// Whether a fleet is worth reporting by class: it holds heat pumps or EV chargers.
    static bool wanted(const pem::ClassBreakdown& fleet);

    /// Adds the period the fleet has just simulated.
    void add(const pem::ClassBreakdown& fleet);
    nlohmann::ordered_json to_json() const;

  private:
    struct PerClass {
        std::int64_t devices = 0;
        double p_sum_mw = 0.0, base_sum_mw = 0.0, sq_regulation_mw2 = 0.0;
        double opted_out_device_periods = 0.0;
        std::int64_t qos_violations = 0, optout_events = 0;
        double p_base_before_mw = 0.0;  // the baseline the period was planned on
    };
    std::array<PerClass, pem::kDeviceClasses> classes_;
    std::int64_t periods_ = 0;
    pem::EvSessionTally sessions_start_, sessions_now_;
};

}  // namespace packetgrid::sim
