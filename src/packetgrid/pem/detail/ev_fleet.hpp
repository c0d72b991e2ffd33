// SPDX-License-Identifier: MIT
#pragma once

// The EV chargers of a fleet: their sessions and the step loop (internal to the fleet;
// docs/pem.md, "EV charger").

#include <algorithm>
#include <cstdint>
#include <span>
#include <vector>

#include "packetgrid/pem/detail/device_step.hpp"
#include "packetgrid/pem/ev_charger.hpp"

namespace packetgrid::pem {
struct PacketRequest;
struct EvSessionTally;
namespace detail {

class EvFleet {
  public:
    /// Draws each charger's first session: the first of the day before the clock's start
    /// that is still to depart. `clock_start_hour` is the time of day at clock 0.
    void init(std::span<const EvChargerOptions> groups,
              std::uint64_t seed,
              std::uint32_t first_device,
              double clock_start_hour);
    std::int64_t size() const { return static_cast<std::int64_t>(chargers_.size()); }

    /// Steps chargers [lo, hi) over [clock_s, clock_s + dt): arrivals at the step's start,
    /// charging, departures at its end (a car leaves at the first step end at or after its
    /// departure time), then timers, opt-out and requests. `records` as for the heat pumps.
    void step(std::int64_t lo,
              std::int64_t hi,
              const StepContext& ctx,
              StepSums& block,
              EvSessionTally& sessions,
              std::vector<PacketRequest>& out,
              StepTerms* records);

    bool grant(std::int64_t u, int packet_steps);
    Mode mode(std::int64_t u) const { return chargers_[idx(u)].mode; }
    /// Laxity over time left (0: must charge from now to the end; 1: done); 1 unplugged.
    double z(std::int64_t u, double clock_s) const;
    double e_j(std::int64_t u, double clock_s) const;
    double e_capacity_j(std::int64_t u) const;
    float power_kw(std::int64_t u) const { return chargers_[idx(u)].power_w * 1e-3f; }
    bool plugged(std::int64_t u) const { return chargers_[idx(u)].plugged; }
    const EvSession& session(std::int64_t u) const { return chargers_[idx(u)].s; }

  private:
    struct Charger {
        EvSession s;
        double e_del_j = 0.0;   // delivered to the battery this session
        double charge_w = 0.0;  // eta P: battery power while charging
        // The session's baseline, grid W: its energy spread evenly from plug-in to departure.
        // Its integral over the session is the energy the car takes, whatever the schedule,
        // so a fleet held at its baseline neither lends to nor borrows from its other
        // devices (the remaining-over-time-left rate does not integrate to it: docs/pem.md,
        // "EV charger").
        double base_w = 0.0;
        float power_w = 0.0f, efficiency = 1.0f;
        float req_budget = 0.0f;
        std::int32_t timer = 0, lockout = 0;
        std::int32_t day = 0;
        std::uint16_t group = 0;
        Mode mode = Mode::kOff;
        bool plugged = false, done = false;
    };
    static std::size_t idx(std::int64_t u) { return static_cast<std::size_t>(u); }
    // The energy the latest possible schedule (full power up to departure) has delivered by
    // t: the floor of the session's band.
    static double late_j(const Charger& c, double t_s) {
        return std::max(0.0, c.s.energy_j - c.charge_w * (c.s.departure_s - t_s));
    }
    void draw_session(Charger& c, std::uint32_t device) const;
    void next_session(Charger& c, std::uint32_t device, double after_s) const;
    void arrive(Charger& c, double t_s) const;
    void decide(Charger& c,
                std::int64_t u,
                double t1,
                StepTerms& t,
                const StepContext& ctx,
                std::vector<PacketRequest>& out) const;

    std::vector<Charger> chargers_;
    std::vector<EvChargerOptions> groups_;
    std::uint64_t seed_ = 0;
    std::uint32_t first_device_ = 0;
    double clock_start_hour_ = 0.0;
};

}  // namespace detail
}  // namespace packetgrid::pem
