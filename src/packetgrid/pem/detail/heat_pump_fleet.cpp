// SPDX-License-Identifier: MIT
#include "packetgrid/pem/detail/heat_pump_fleet.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "packetgrid/core/rng.hpp"
#include "packetgrid/pem/fleet.hpp"
#include "packetgrid/pem/water_heater.hpp"

namespace packetgrid::pem::detail {

void HeatPumpFleet::init(std::span<const HeatPumpOptions> groups,
                         std::uint64_t seed,
                         std::uint32_t first_device,
                         double dt_s) {
    first_device_ = first_device;
    houses_.clear();
    std::uint32_t d = first_device;
    for (const auto& g : groups) {
        for (std::int64_t k = 0; k < g.count; ++k, ++d) {
            core::RandomStream rng(seed, d, 0, core::RngPurpose::kInitialState);
            House h;
            const double set_f =
                g.setpoint_mean_f + g.setpoint_sd_f * std::clamp(rng.normal(), -3.0, 3.0);
            const double ua_scale = std::clamp(1.0 + g.ua_spread * rng.normal(), 0.5, 1.5);
            h.p = {btu_per_f_to_j_per_k(g.air_capacity_btu_per_f),
                   btu_per_f_to_j_per_k(g.mass_capacity_btu_per_f),
                   btu_per_h_f_to_w_per_k(g.ua_btu_per_h_f) * ua_scale,
                   btu_per_h_f_to_w_per_k(g.mass_conductance_btu_per_h_f)};
            h.prop = EtpPropagator(h.p, dt_s);
            h.sign = g.mode == HvacMode::kHeating ? 1.0 : -1.0;
            h.band_k = fahrenheit_delta_to_kelvin(2.0 * g.band_half_width_f);
            h.edge_c = fahrenheit_to_celsius(set_f - h.sign * g.band_half_width_f);
            h.cop = g.cop;
            h.margin = g.reentry_margin;
            h.power_w = static_cast<float>(g.power_kw * 1e3);
            h.gain_w = static_cast<float>(g.internal_gain_w);
            h.min_on_steps = static_cast<std::int32_t>(std::llround(g.min_on_s / dt_s));
            h.min_off_steps = static_cast<std::int32_t>(std::llround(g.min_off_s / dt_s));
            h.air_c = h.edge_c + h.sign * h.band_k * rng.uniform();
            // The mass where it would settle with the air held here (its share of the gains
            // flowing out through the air); the burn-in spreads the rest.
            h.mass_c = h.air_c + 0.5 * g.internal_gain_w / h.p.mass_conductance_w_per_k;
            h.req_budget = static_cast<float>(rng.exponential());
            houses_.push_back(h);
        }
    }
}

double HeatPumpFleet::z(std::int64_t u) const {
    return z_of(houses_[idx(u)]);
}

double HeatPumpFleet::e_j(std::int64_t u) const {
    const House& h = houses_[idx(u)];
    // Heat above the band edge in both nodes, in electricity (heat / COP): what the grid
    // would have to supply to put it back, so the fleet's energy books stay in grid MWh.
    return h.sign *
           (h.p.air_capacity_j_per_k * (h.air_c - h.edge_c) +
            h.p.mass_capacity_j_per_k * (h.mass_c - h.edge_c)) /
           h.cop;
}

double HeatPumpFleet::e_capacity_j(std::int64_t u) const {
    const House& h = houses_[idx(u)];
    return (h.p.air_capacity_j_per_k + h.p.mass_capacity_j_per_k) * h.band_k / h.cop;
}

bool HeatPumpFleet::grant(std::int64_t u, int packet_steps) {
    House& h = houses_[idx(u)];
    if (h.mode != Mode::kOff || h.lockout > 0) return false;
    h.mode = Mode::kCharge;
    h.timer = packet_steps;
    h.on_steps = 0;
    return true;
}

// The PEM state machine with the compressor's protection (docs/pem.md, "Heat pump"): a
// compressor that is off stays off for min_off steps, one that is on stays on for min_on.
// A packet is never shorter than min_on (FleetOptions::is_valid), so only an opt-out waits.
void HeatPumpFleet::transition(House& h, double z, StepTerms& t, const StepContext& ctx) const {
    const bool was_on = is_on(h.mode);
    Mode m = h.mode;
    if (m == Mode::kCharge && --h.timer == 0) {
        m = Mode::kOff;
        ++t.expiries;
    }
    const bool may_stop = !was_on || h.on_steps >= h.min_on_steps;
    const bool may_start = was_on || h.lockout == 0;
    if (z < 0.0 && m != Mode::kOptOutOn) {
        if (may_start) {
            m = Mode::kOptOutOn;
            ++t.optout_events;
        }
    } else if (z > 1.0 && m != Mode::kOptOutOff) {
        if (may_stop) {
            m = Mode::kOptOutOff;
            ++t.optout_events;
        }
    } else if (m == Mode::kOptOutOn && z >= h.margin && may_stop) {
        m = Mode::kOff;
    } else if (m == Mode::kOptOutOff && z <= 1.0 - h.margin) {
        m = Mode::kOff;
    }
    if (m != Mode::kCharge && h.mode == Mode::kCharge) h.timer = 0;
    if (was_on && !is_on(m)) {
        h.lockout = std::max(h.min_off_steps, ctx.lockout_steps);
        h.on_steps = 0;
    } else if (!was_on && is_on(m)) {
        h.on_steps = 0;
    }
    h.mode = m;
}

// Electric power that would hold the air at the band edge z (0 or 1) now, with the mass
// taking heat from it (or giving it) at the present gap. At z = 1 it is the most a house can
// sustain however many packets it were granted: its air node is small (minutes of heating
// fill the band), so the request-rate estimate alone overstates it. At z = 0 it is the least
// it can sustain: below the edge it is forced on (docs/pem.md, "Heat pump").
double HeatPumpFleet::holding_w(const House& h, double z, const StepContext& ctx) const {
    const double edge_c = h.edge_c + h.sign * h.band_k * z;
    const double q_hvac_w = h.p.ua_w_per_k * (edge_c - ctx.outdoor_next_c) +
                            h.p.mass_conductance_w_per_k * (edge_c - h.mass_c) - 0.5 * h.gain_w;
    return std::clamp(h.sign * q_hvac_w / h.cop, 0.0, static_cast<double>(h.power_w));
}

void HeatPumpFleet::request(House& h,
                            std::int64_t u,
                            double z,
                            StepTerms& t,
                            const StepContext& ctx,
                            std::vector<PacketRequest>& out) const {
    const double packet_s = ctx.packet_steps * ctx.dt_s;
    const double pw = h.power_w;
    // Set-point z = 1/2: the hazard is 1/M there (docs/pem.md, "Request hazard").
    const double mu = charge_hazard_per_s(z, 0.5, ctx.mttr_s);
    const Mode m = h.mode;
    if (m != Mode::kOptOutOn) t.p_min_w = holding_w(h, 0.0, ctx);
    if (m == Mode::kCharge || m == Mode::kOff)
        t.p_max_w = std::max(
            t.p_min_w, std::min(pw * renewal_on_fraction(
                                         z, mu, packet_s,
                                         std::max(h.min_off_steps, ctx.lockout_steps) * ctx.dt_s),
                                holding_w(h, 1.0, ctx)));
    if (m == Mode::kOff) {
        if (h.lockout > 0) return;
        t.ramp_up_w_per_s = pw * std::min(mu, 1.0 / ctx.dt_s);
        draw_request(h.req_budget, mu, static_cast<std::uint32_t>(first_device_ + u),
                     h.power_w * 1e-3f, ctx, out);
    } else if (m == Mode::kCharge) {
        charge_packet_terms(t, pw, packet_s);
    } else if (m == Mode::kOptOutOn) {
        forced_on_terms(t, pw);
    } else {
        t.opted_out = 1;
    }
}

void HeatPumpFleet::step(std::int64_t lo,
                         std::int64_t hi,
                         const StepContext& ctx,
                         StepSums& block,
                         std::vector<PacketRequest>& out,
                         StepTerms* records) {
    const double dt = ctx.dt_s;
    StepSums sums;
    for (std::int64_t u = lo; u < hi; ++u) {
        House& h = houses_[idx(u)];
        StepTerms t;
        const bool on = is_on(h.mode);
        const bool free_to_start = h.lockout == 0;  // over the whole step
        if (!on && h.lockout > 0) --h.lockout;      // the min-off clock runs while it is off
        const double p_w = on ? h.power_w : 0.0;
        const double q_half_w = 0.5 * h.gain_w;
        const double a0 = h.air_c;
        const EtpStep r = advance_etp(h.p, h.prop, a0, h.mass_c, ctx.outdoor_c,
                                      (on ? h.sign * h.cop * p_w : 0.0) + q_half_w, q_half_w, dt);
        h.air_c = r.air_c;
        h.mass_c = r.mass_c;
        if (on) ++h.on_steps;
        t.p_w = p_w;
        t.grid_in_j = p_w * dt;
        // Heat through the envelope less the internal gains, in electricity (heat / COP),
        // from the step's exact mean air temperature: with the stored energy (e_j) it closes
        // the balance grid_in = delta S + standby only if the ETP step is exact.
        t.standby_j =
            h.sign * (h.p.ua_w_per_k * (r.mean_air_c - ctx.outdoor_c) - h.gain_w) * dt / h.cop;

        // A QoS violation: beyond the band by more than this step's drift (so beyond it at
        // the step's start already) with the compressor free to act and pushing the wrong
        // way. The opt-out acts at once unless the compressor's protection holds it.
        const double z = z_of(h);
        const double drift_z = std::abs(h.air_c - a0) / h.band_k;
        if ((-z > drift_z && !on && free_to_start) ||
            (z - 1.0 > drift_z && on && h.on_steps > h.min_on_steps))
            ++t.qos_violations;

        transition(h, z, t, ctx);
        request(h, u, z, t, ctx, out);
        t.e_j = e_j(u);
        // The power that keeps the house's heat where it is: the envelope's loss at this air
        // temperature less the gains (both nodes together, so that a fleet held at its
        // baseline keeps its energy; holding the air alone, the mass's pull included, was
        // tried and tracked worse: docs/pem.md, "A mixed fleet").
        const double need_w = h.sign * (h.p.ua_w_per_k * (h.air_c - ctx.outdoor_next_c) - h.gain_w);
        t.p_base_w = std::clamp(need_w / h.cop, 0.0, static_cast<double>(h.power_w));
        if (records != nullptr) records[first_device_ + u] = t;
        sums.add(t);
    }
    block = sums;
}

}  // namespace packetgrid::pem::detail
