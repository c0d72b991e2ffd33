// SPDX-License-Identifier: MIT
#pragma once

// Sign convention: consumption-positive MW; p_ref_mw is regulation power (docs/design.md,
// "Signs").

#include <atomic>
#include <cstdint>
#include <optional>

#include "packetgrid/pem/fleet.hpp"
#include "packetgrid/pem/virtual_battery.hpp"

namespace packetgrid::pem {

/// What the grid side and its controllers see of a VPP, whatever is behind it (a PEM fleet
/// and its coordinator, a grid-scale battery; later the same over the network). The engine
/// calls step() at the start of each of the VPP's periods with the reference for it.
class Vpp {
  public:
    virtual ~Vpp() = default;
    /// Brings the VPP to its state at t = 0. Throws core::Interrupted when `stop` (may be
    /// null) is set before it is done.
    virtual void burn_in(const std::atomic<bool>* stop = nullptr) { (void)stop; }
    /// Length of one period, seconds.
    virtual double period_s() const = 0;
    /// Follows `p_ref_mw` over the coming period; returns the report of that period.
    virtual const VirtualBatteryReport& step(double p_ref_mw) = 0;
    virtual const VirtualBatteryReport& report() const = 0;
    /// Devices behind it (1 for a battery).
    virtual std::int64_t devices() const = 0;
    /// Its figures by kind of device for the period just run, when its devices run in this
    /// process (a PEM fleet); nullopt otherwise (a battery, a fleet over the network).
    virtual std::optional<ClassBreakdown> classes() const { return std::nullopt; }
};

}  // namespace packetgrid::pem
