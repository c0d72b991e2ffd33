// SPDX-License-Identifier: MIT
#pragma once

// The terms a device contributes to its fleet's step sums, and the one order they are added
// in. The in-process fleet sums its devices' terms; the VPP server sums the same terms from
// the devices' status reports (docs/protocol.md, "How the server decides"). Floating-point addition
// is not associative, so both add them in the order OrderedFleetSum defines, and get the same bits.

#include <cstdint>

namespace packetgrid::pem {

/// One step's sums, in W and J: of one device (its record, Fleet::record_devices), of a
/// block of devices, or of the fleet.
struct StepSums {
    double p_w = 0, p_base_w = 0, e_j = 0, p_on_w = 0, p_max_w = 0, p_min_w = 0;
    double ramp_up_w_per_s = 0, ramp_down_w_per_s = 0;
    double grid_in_j = 0, standby_j = 0, draw_j = 0, conversion_j = 0;
    std::int64_t devices_on = 0, opted_out = 0, optout_events = 0, expiries = 0;
    std::int64_t qos_violations = 0, draw_excursions = 0;
    void add(const StepSums& other);
};

/// Devices per block of the fleet's sums (fixed: the order never depends on threads).
inline constexpr std::int64_t kFleetBlockDevices = 4096;

/// The fleet's summation order: devices by kind (water heaters, then batteries) and id,
/// into blocks of kFleetBlockDevices of one kind; each device's terms into its block, the
/// blocks into the total in order. The fleet sums each block on a worker and hands the
/// block to add_block(); the VPP server hands every reported device to add_device() in the
/// same order.
class OrderedFleetSum {
  public:
    /// The next device's terms (`battery`: its kind), in the order above.
    void add_device(bool battery, const StepSums& device);
    /// A whole block summed elsewhere, in block order.
    void add_block(const StepSums& block);
    /// The total of everything added (a started block included).
    StepSums total() const;

  private:
    StepSums total_, block_;
    std::int64_t in_block_ = 0;
    bool block_battery_ = false;
};

struct FleetStepStats;
/// The fleet's step statistics from its summed terms (every field but requests and
/// e_capacity_mwh, which are not sums of the step).
void set_stats_from_sums(const StepSums& total, FleetStepStats* stats);

}  // namespace packetgrid::pem
