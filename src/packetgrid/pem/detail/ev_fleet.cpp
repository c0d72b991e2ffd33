// SPDX-License-Identifier: MIT
#include "packetgrid/pem/detail/ev_fleet.hpp"

#include <algorithm>
#include <cmath>

#include "packetgrid/core/rng.hpp"
#include "packetgrid/pem/fleet.hpp"

namespace packetgrid::pem::detail {

namespace {
// Days are keyed into the random stream's step counter with this offset, so that the day
// before the clock's start (-1) has a stream of its own.
constexpr std::int64_t kDayOffset = 1 << 20;
}  // namespace

void EvFleet::draw_session(Charger& c, std::uint32_t device) const {
    core::RandomStream rng(seed_, device, static_cast<std::uint64_t>(c.day + kDayOffset),
                           core::RngPurpose::kEvSession);
    const double arrival = rng.normal();
    const double dwell = rng.normal();
    const double energy = rng.uniform();
    c.s = ev_session(groups_[c.group], c.day, clock_start_hour_, arrival, dwell, energy);
}

// The next session arriving at or after after_s (a day whose car would arrive before the
// last one left is skipped: one car per charger).
void EvFleet::next_session(Charger& c, std::uint32_t device, double after_s) const {
    do {
        ++c.day;
        draw_session(c, device);
    } while (c.s.arrival_s < after_s);
}

void EvFleet::arrive(Charger& c, double t_s) const {
    c.plugged = true;
    c.done = false;
    c.mode = Mode::kOff;
    c.timer = 0;
    // A car plugged in at the step boundary after its arrival: trim a need that the time
    // left at full power no longer covers, so every session starts deliverable.
    c.s.energy_j = std::min(c.s.energy_j, c.charge_w * (c.s.departure_s - t_s));
    c.base_w = c.s.energy_j / c.efficiency / (c.s.departure_s - t_s);
}

void EvFleet::init(std::span<const EvChargerOptions> groups,
                   std::uint64_t seed,
                   std::uint32_t first_device,
                   double clock_start_hour) {
    groups_.assign(groups.begin(), groups.end());
    seed_ = seed;
    first_device_ = first_device;
    clock_start_hour_ = clock_start_hour;
    chargers_.clear();
    std::uint32_t d = first_device;
    for (std::size_t gi = 0; gi < groups.size(); ++gi) {
        const auto& g = groups[gi];
        for (std::int64_t k = 0; k < g.count; ++k, ++d) {
            Charger c;
            c.group = static_cast<std::uint16_t>(gi);
            c.power_w = static_cast<float>(g.power_kw * 1e3);
            c.efficiency = static_cast<float>(g.efficiency);
            c.charge_w = static_cast<double>(c.power_w) * c.efficiency;
            c.day = -1;
            draw_session(c, d);
            while (c.s.departure_s <= 0.0) next_session(c, d, c.s.departure_s);
            if (c.s.arrival_s < 0.0) {
                // Plugged in before the clock starts: charged uncoordinated since arrival.
                arrive(c, 0.0);
                c.e_del_j = std::min(c.s.energy_j, c.charge_w * -c.s.arrival_s);
                c.done = c.e_del_j >= c.s.energy_j;
                c.base_w = (c.s.energy_j - c.e_del_j) / c.efficiency / c.s.departure_s;
            }
            core::RandomStream rng(seed, d, 0, core::RngPurpose::kInitialState);
            c.req_budget = static_cast<float>(rng.exponential());
            chargers_.push_back(c);
        }
    }
}

double EvFleet::z(std::int64_t u, double clock_s) const {
    const Charger& c = chargers_[idx(u)];
    if (!c.plugged || c.done) return 1.0;
    const double left_s = c.s.departure_s - clock_s;
    if (left_s <= 0.0) return 0.0;
    return ev_laxity_s(c.s.energy_j - c.e_del_j, left_s, c.charge_w) / left_s;
}

double EvFleet::e_j(std::int64_t u, double clock_s) const {
    const Charger& c = chargers_[idx(u)];
    return c.plugged ? c.e_del_j - late_j(c, clock_s) : 0.0;
}

double EvFleet::e_capacity_j(std::int64_t u) const {
    return groups_[chargers_[idx(u)].group].energy_max_kwh * 3.6e6;
}

bool EvFleet::grant(std::int64_t u, int packet_steps) {
    Charger& c = chargers_[idx(u)];
    if (c.mode != Mode::kOff || !c.plugged || c.done || c.lockout > 0) return false;
    c.mode = Mode::kCharge;
    c.timer = packet_steps;
    return true;
}

// Timers, the opt-out and the request of a plugged charger at the step's end t1.
void EvFleet::decide(Charger& c,
                     std::int64_t u,
                     double t1,
                     StepTerms& t,
                     const StepContext& ctx,
                     std::vector<PacketRequest>& out) const {
    const double remaining_j = c.s.energy_j - c.e_del_j;
    if (remaining_j <= 0.0) {
        c.done = true;  // a packet still running is cut short: the car is full
        c.mode = Mode::kOff;
        c.timer = 0;
        return;
    }
    const double left_s = c.s.departure_s - t1;
    const double laxity_s = ev_laxity_s(remaining_j, left_s, c.charge_w);
    const double z = left_s > 0.0 ? laxity_s / left_s : 0.0;
    if (c.mode == Mode::kCharge && --c.timer == 0) {
        c.mode = Mode::kOff;
        c.lockout = ctx.lockout_steps;
        ++t.expiries;
    }
    // Opt out once two more idle steps would leave too little time: from here the car
    // charges to the end, which keeps its laxity (>= one step) and finishes it by departure.
    // It does not re-enter: its laxity no longer grows.
    if (laxity_s < 2.0 * ctx.dt_s && c.mode != Mode::kOptOutOn) {
        c.mode = Mode::kOptOutOn;
        c.timer = 0;
        ++t.optout_events;
    }
    const double pw = c.power_w;
    const double packet_s = ctx.packet_steps * ctx.dt_s;
    const double mu = charge_hazard_per_s(z, 0.5, ctx.mttr_s);
    if (c.mode == Mode::kOptOutOn) {
        forced_on_terms(t, pw);
        return;
    }
    t.p_max_w = pw * renewal_on_fraction(z, mu, packet_s);
    if (c.mode == Mode::kCharge) {
        charge_packet_terms(t, pw, packet_s);
        return;
    }
    if (c.lockout > 0) {
        --c.lockout;
        return;
    }
    t.ramp_up_w_per_s = pw * std::min(mu, 1.0 / ctx.dt_s);
    draw_request(c.req_budget, mu, static_cast<std::uint32_t>(first_device_ + u), c.power_w * 1e-3f,
                 ctx, out);
}

void EvFleet::step(std::int64_t lo,
                   std::int64_t hi,
                   const StepContext& ctx,
                   StepSums& block,
                   EvSessionTally& sessions,
                   std::vector<PacketRequest>& out,
                   StepTerms* records) {
    const double dt = ctx.dt_s, t0 = ctx.clock_s, t1 = ctx.clock_s + ctx.dt_s;
    StepSums sums;
    for (std::int64_t u = lo; u < hi; ++u) {
        Charger& c = chargers_[idx(u)];
        const auto device = static_cast<std::uint32_t>(first_device_ + u);
        StepTerms t;
        if (!c.plugged && t0 >= c.s.arrival_s) arrive(c, t0);
        if (c.plugged) {
            if (is_on(c.mode)) {
                const double e = std::min(c.charge_w * dt, c.s.energy_j - c.e_del_j);
                c.e_del_j += e;
                t.p_w = e / c.efficiency / dt;
                t.grid_in_j = t.p_w * dt;
                t.conversion_j = t.grid_in_j - e;
            }
            // The band's floor rises as departure nears; the energy it takes from S is the
            // session's "draw" (docs/pem.md, "EV charger": the energy books).
            const double late1 = late_j(c, t1);
            t.draw_j = late1 - late_j(c, t0);
            if (t1 >= c.s.departure_s) {
                // A session is on time if it got all but a rounding of its energy.
                const bool on_time = c.s.energy_j - c.e_del_j <= 1e-9 * c.s.energy_j;
                ++sessions.ended;
                if (on_time)
                    ++sessions.on_time;
                else
                    ++t.qos_violations;
                t.draw_j += c.e_del_j - late1;  // what the car takes away
                c.plugged = false;
                c.mode = Mode::kOff;
                c.timer = 0;
                c.e_del_j = 0.0;
                next_session(c, device, t1);
            } else {
                decide(c, u, t1, t, ctx, out);
                t.e_j = c.e_del_j - late1;
                t.p_base_w = c.base_w;
            }
        }
        if (records != nullptr) records[device] = t;
        sums.add(t);
    }
    block = sums;
}

}  // namespace packetgrid::pem::detail
