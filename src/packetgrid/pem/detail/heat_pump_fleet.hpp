// SPDX-License-Identifier: MIT
#pragma once

// The heat pumps of a fleet: their houses' state and the step loop (internal to the fleet;
// docs/pem.md, "Heat pump").

#include <cstdint>
#include <span>
#include <vector>

#include "packetgrid/pem/detail/device_step.hpp"
#include "packetgrid/pem/heat_pump.hpp"

namespace packetgrid::pem {
struct PacketRequest;
namespace detail {

class HeatPumpFleet {
  public:
    /// Draws each house's parameters and state. `first_device` is the fleet index of the
    /// first heat pump.
    void init(std::span<const HeatPumpOptions> groups,
              std::uint64_t seed,
              std::uint32_t first_device,
              double dt_s);
    std::int64_t size() const { return static_cast<std::int64_t>(houses_.size()); }

    /// Steps houses [lo, hi): physics over the step with the current compressor states,
    /// then timers, opt-out checks and the requests at the step's end. `records` is the
    /// fleet's per-device record array when recording, else null. Each house's terms go to
    /// a record first and are rounded into the sums once, whether recorded or not.
    void step(std::int64_t lo,
              std::int64_t hi,
              const StepContext& ctx,
              StepSums& block,
              std::vector<PacketRequest>& out,
              StepTerms* records);

    /// Starts a packet on house u if it is idle; false if it is not.
    bool grant(std::int64_t u, int packet_steps);
    Mode mode(std::int64_t u) const { return houses_[idx(u)].mode; }
    double z(std::int64_t u) const;
    double air_c(std::int64_t u) const { return houses_[idx(u)].air_c; }
    double e_j(std::int64_t u) const;
    double e_capacity_j(std::int64_t u) const;
    float power_kw(std::int64_t u) const { return houses_[idx(u)].power_w * 1e-3f; }

  private:
    struct House {
        EtpParams p;
        EtpPropagator prop;
        double air_c = 0.0, mass_c = 0.0;
        double edge_c = 0.0;  // band edge where z = 0 (the lower in heating)
        double sign = 1.0;    // +1 heating, -1 cooling: z = sign (T_a - edge) / band
        double band_k = 0.0;
        double cop = 1.0;
        double margin = 0.0;  // re-entry hysteresis, fraction of the band
        float power_w = 0.0f, gain_w = 0.0f;
        float req_budget = 0.0f;
        std::int32_t timer = 0, lockout = 0, on_steps = 0;
        std::int32_t min_on_steps = 0, min_off_steps = 0;
        Mode mode = Mode::kOff;
    };
    static std::size_t idx(std::int64_t u) { return static_cast<std::size_t>(u); }
    double z_of(const House& h) const { return h.sign * (h.air_c - h.edge_c) / h.band_k; }
    void transition(House& h, double z, StepTerms& t, const StepContext& ctx) const;
    double holding_w(const House& h, double z, const StepContext& ctx) const;
    void request(House& h,
                 std::int64_t u,
                 double z,
                 StepTerms& t,
                 const StepContext& ctx,
                 std::vector<PacketRequest>& out) const;

    std::vector<House> houses_;
    std::uint32_t first_device_ = 0;
};

}  // namespace detail
}  // namespace packetgrid::pem
