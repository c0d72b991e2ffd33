// SPDX-License-Identifier: MIT
// The fleet's step: the water-heater and battery loops (about 60 % of the time of a paper
// run) with the helpers they inline, the dispatch of blocks to threads and the sums. The
// set-up and the per-device queries are in fleet_devices.cpp.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "packetgrid/core/rng.hpp"
#include "packetgrid/pem/detail/fleet_impl.hpp"

namespace packetgrid::pem {

namespace {

using detail::BatteryConstants;
using detail::BatteryState;
using detail::blocks_of;
using detail::is_on;
using detail::kBlock;
using detail::TankConstants;
using detail::TankGroup;
using detail::TankState;
using detail::term_sink;

// A tank's forecast uncoordinated mean power, W: standby loss plus the expected draws of the
// coming step (draw-profile factor f_next). The fleet's p_base_mw sums it.
inline double tank_baseline_w(double ua_w_per_k,
                              double temp_c,
                              double ambient_c,
                              double f_next,
                              double mean_draw_w_per_k,
                              double inlet_c) {
    return ua_w_per_k * (temp_c - ambient_c) + f_next * mean_draw_w_per_k * (temp_c - inlet_c);
}

// The helpers of step_water_heaters: each runs within its one pass over the block's tanks
// (called once per instantiation, so inlined there), writing its terms into the device's
// sink (its record or the block's sums, detail::term_sink).

// The tank's temperature at the step's end: exact over a draw (advance_tank), else the
// exponential step; the step's draw and standby energies go into the sink.
template <class Sink>
inline double tank_end_temp_c(const TankConstants& c,
                              const TankGroup& g,
                              TankState& st,
                              bool on,
                              double p_w,
                              double dt_s,
                              Sink& s) {
    const double t0 = st.temp_c;
    double t1;
    if (st.draw_steps_left > 0) {
        const TankParams p{g.capacity_j_per_k, c.ua_w_per_k, g.power_w, g.inlet_c, g.ambient_c};
        const TankStep r = advance_tank(p, t0, on, st.draw_w_per_k, dt_s);
        t1 = r.temp_c;
        --st.draw_steps_left;
        const double draw_j = st.draw_w_per_k * (r.mean_temp_c - g.inlet_c) * dt_s;
        s.draw_j += draw_j;
        s.standby_j += p_w * dt_s - g.capacity_j_per_k * (t1 - t0) - draw_j;
    } else {
        // Exact exponential step written as T + (T_inf - T)(1 - e^(-dt/tau)), the gain
        // held in float: its relative error (6e-8) is that of the tiny change, not of T.
        const double tinf = on ? c.tinf_on_c : g.tinf_off_c;
        t1 = t0 + (tinf - t0) * static_cast<double>(c.gain);
        s.standby_j += p_w * dt_s - g.capacity_j_per_k * (t1 - t0);
    }
    return t1;
}

// Beyond the band by more than one step's largest drift (tol_k): a violation while the
// element pushes the wrong way (idle below, heating above), a draw excursion below it with
// the element on, which no controller can prevent (docs/pem.md, "QoS check").
template <class Sink>
inline void count_band_violations(
    const TankConstants& c, const TankGroup& g, double t1, bool on, Sink& s) {
    const double band = g.band_k;
    const double below = c.t_min_c - t1;
    if (below > c.tol_k) {
        on ? ++s.draw_excursions : ++s.qos_violations;
    } else if (-below - band > c.tol_k && on) {
        ++s.qos_violations;
    }
}

// The tank's mode after the step, stored in its state: a charge packet expires (then a
// lockout), leaving the band forces an opt-out, and an opted-out tank re-enters past the
// margin (with a lockout).
template <class Sink>
inline Mode next_tank_mode(
    TankState& st, double z, std::int32_t lockout_steps, double margin, Sink& s) {
    Mode m = st.mode;
    if (m == Mode::kCharge && --st.timer == 0) {
        m = Mode::kOff;
        st.lockout = lockout_steps;
        ++s.expiries;
    }
    if (z < 0.0 && m != Mode::kOptOutOn) {
        m = Mode::kOptOutOn;
        ++s.optout_events;
    } else if (z > 1.0 && m != Mode::kOptOutOff) {
        m = Mode::kOptOutOff;
        ++s.optout_events;
    } else if ((m == Mode::kOptOutOn && z >= margin) ||
               (m == Mode::kOptOutOff && z <= 1.0 - margin)) {
        m = Mode::kOff;
        st.lockout = lockout_steps;
    }
    if (m != st.mode && st.mode == Mode::kCharge) st.timer = 0;
    st.mode = m;
    return m;
}

// The tank's power terms for its mode after the step: what it could sustain if its requests
// were granted (idle or charging), what it draws (charging or forced on), how fast it could
// stop (a packet's end), and whether it is opted out. An idle tank's request terms are the
// caller's (they draw random numbers).
template <class Sink>
inline void add_tank_power_terms(
    Mode m, double z, double pw, double packet_rate, int packet_steps, double dt_s, Sink& s) {
    if (m == Mode::kCharge || m == Mode::kOff) {
        // The renewal fraction delta mu / (1 + delta mu) written as a / (z + a), a = delta
        // rate (1 - z): its division starts from z as the hazard's does instead of waiting on
        // it (the chain was the loop's longest, docs/benchmarks.md "Fleet step").
        const double a = (1.0 - z) * packet_rate;
        s.p_max_w += pw * (z <= 0.0 ? 1.0 : z >= 1.0 ? 0.0 : a / (z + a));
    }
    if (m == Mode::kCharge) {
        s.p_on_w += pw;
        ++s.devices_on;
        s.ramp_down_w_per_s += pw / (packet_steps * dt_s);
    } else if (m == Mode::kOptOutOn) {
        s.p_max_w += pw;
        s.p_min_w += pw;
        s.p_on_w += pw;
        ++s.devices_on;
        ++s.opted_out;
    } else if (m != Mode::kOff) {
        ++s.opted_out;
    }
}
}  // namespace

double Fleet::Impl::draw_duration_s(std::int64_t i, core::RandomStream& rng) const {
    const auto& m = draw_models[wh.st[static_cast<std::size_t>(i)].group];
    return rng.lognormal(m.duration_median_s, m.duration_sigma);
}

void Fleet::Impl::start_draw(std::int64_t i, core::RandomStream& rng) {
    const auto u = static_cast<std::size_t>(i);
    const auto& m = draw_models[wh.st[u].group];
    // Stochastic rounding keeps the expected duration exact while events align to steps.
    const double steps = draw_duration_s(i, rng) / dt_s + rng.uniform();
    const auto n = static_cast<std::int32_t>(std::min(steps, 1e6));
    if (n <= 0) return;
    if (wh.st[u].draw_steps_left == 0)
        wh.st[u].draw_w_per_k =
            static_cast<float>(rng.uniform(m.flow_min_w_per_k, m.flow_max_w_per_k));
    wh.st[u].draw_steps_left += n;  // an event during a draw queues behind it at the same flow
}

template <bool kRecord>
void Fleet::Impl::step_water_heaters(std::int64_t lo,
                                     std::int64_t hi,
                                     StepSums& block,
                                     std::vector<PacketRequest>& out,
                                     double f_end,
                                     double f_next) {
    // Raw pointers: the loop writes through `s` and `out`, and without restrict the compiler
    // reloads every vector's data pointer on each device. The state, which start_draw() also
    // writes, is left without restrict.
    auto* __restrict w_draw_gap_s = wh.draw_gap_s.data();
    const TankConstants* __restrict w_c = wh.c.data();
    const TankGroup* __restrict w_groups = wh.groups.data();
    TankState* w_st = wh.st.data();    // start_draw() writes it too: no restrict
    const double rate = 1.0 / mttr_s;  // z_set = 1/2 for a band centred on the set-point
    const double packet_rate = packet_steps * dt_s * rate;
    // The block's sums on the stack: written to `block` (shared with the other workers'
    // blocks in one vector) once, not once per device.
    StepSums sums;
    for (std::int64_t i = lo; i < hi; ++i) {
        const auto u = static_cast<std::size_t>(i);
        const TankConstants& c = w_c[u];
        TankState& st = w_st[u];
        const TankGroup& g = w_groups[st.group];
        // Recording, the device's terms go to its record first (what its status report
        // carries) and are rounded into the sums at its end; else straight into the sums,
        // each rounded as it is added. Each field gets at most one term per device, so
        // both round the same numbers.
        StepTerms terms;
        auto& s = term_sink<kRecord>(terms, sums);
        // Hot-water draw events arriving in this step (non-homogeneous Poisson process,
        // advanced by comparing the profile's integral with the device's next threshold).
        if (st.draw_next < f_end) {
            core::RandomStream rng(seed, static_cast<std::uint32_t>(i), step,
                                   core::RngPurpose::kHotWaterDraw);
            do {
                start_draw(i, rng);
                st.draw_next += w_draw_gap_s[u] * rng.exponential();
            } while (st.draw_next < f_end);
        }
        const bool on = is_on(st.mode);
        const double p_w = on ? g.power_w : 0.0;
        const double t1 = tank_end_temp_c(c, g, st, on, p_w, dt_s, s);
        st.temp_c = t1;
        s.p_w += p_w;
        s.grid_in_j += p_w * dt_s;
        count_band_violations(c, g, t1, on, s);

        const double z = (t1 - c.t_min_c) * g.inv_band_per_k;
        const Mode m = next_tank_mode(st, z, lockout_steps, margin, s);
        const double pw = g.power_w;
        // Charge hazard at this z (set-point z = 1/2) for the request draw.
        const double mu = z <= 0.0   ? std::numeric_limits<double>::infinity()
                          : z >= 1.0 ? 0.0
                                     : (1.0 - z) / z * rate;
        add_tank_power_terms(m, z, pw, packet_rate, packet_steps, dt_s, s);
        if (m == Mode::kOff) {
            if (st.lockout > 0) {
                --st.lockout;
            } else {
                // Integrated-hazard form of the per-step Bernoulli draw: a request fires once
                // the summed hazard passes an Exp(1) threshold, so P(request this step) is
                // exactly 1 - exp(-mu dt) (docs/pem.md, "Request hazard") with one random draw per
                // request.
                s.ramp_up_w_per_s += pw * std::min(mu, 1.0 / dt_s);
                st.req_budget -= static_cast<float>(mu * dt_s);
                if (st.req_budget <= 0.0f) {
                    out.push_back({static_cast<std::uint32_t>(i), static_cast<float>(pw * 1e-3)});
                    core::RandomStream rng(seed, static_cast<std::uint32_t>(i), step,
                                           core::RngPurpose::kRequest);
                    st.req_budget = static_cast<float>(rng.exponential());
                }
            }
        }
        s.e_j += g.capacity_j_per_k * (t1 - c.t_min_c);
        s.p_base_w +=
            tank_baseline_w(c.ua_w_per_k, t1, g.ambient_c, f_next, c.mean_draw_w_per_k, g.inlet_c);
        if constexpr (kRecord) {
            sums.add(terms);
            records[static_cast<std::size_t>(i)] = terms;
        }
    }
    block = sums;
}

template <bool kRecord>
void Fleet::Impl::step_batteries(std::int64_t lo,
                                 std::int64_t hi,
                                 StepSums& block,
                                 std::vector<PacketRequest>& out) {
    StepSums sums;  // on the stack, as for the water heaters
    for (std::int64_t j = lo; j < hi; ++j) {
        const auto u = static_cast<std::size_t>(j);
        // Recording, the device's terms go to its record first (what its status report
        // carries) and are rounded into the sums at its end; else straight into the sums,
        // each rounded as it is added. Each field gets at most one term per device, so
        // both round the same numbers.
        StepTerms terms;
        auto& s = term_sink<kRecord>(terms, sums);
        const BatteryConstants& k = bat.c[u];
        BatteryState& b = bat.st[u];
        Mode m = b.mode;
        const double p_kw = is_on(m) ? k.power_kw : (m == Mode::kDischarge ? -k.power_kw : 0.0);
        const double e0 = b.e_kwh;
        const double e1 = advance_battery_kwh(e0, p_kw, k.eta_ch, k.eta_dis, dt_s);
        b.e_kwh = e1;
        const double grid_kwh = p_kw * dt_s / 3600.0;
        s.p_w += p_kw * 1e3;
        s.grid_in_j += grid_kwh * 3.6e6;
        s.conversion_j += (grid_kwh - (e1 - e0)) * 3.6e6;

        const double z = (e1 - k.e_min_kwh) * k.inv_band_per_kwh;
        if ((z < -k.tol_z && p_kw <= 0.0) || (z > 1.0 + k.tol_z && p_kw > 0.0)) ++s.qos_violations;

        if ((m == Mode::kCharge || m == Mode::kDischarge) && --b.timer == 0) {
            m = Mode::kOff;
            b.lockout = lockout_steps;
            ++s.expiries;
        }
        if (z < 0.0 && m != Mode::kOptOutOn) {
            // Below its band a battery protects its reserve: forced charge until re-entry.
            m = Mode::kOptOutOn;
            ++s.optout_events;
        } else if (z > 1.0 && m != Mode::kOptOutOff && m != Mode::kDischarge) {
            // Above its band a battery stops charging and opts out; unlike a tank it does not
            // drift back, so while opted out it still offers discharge packets (mu_d is
            // infinite there) and re-enters once a discharge takes it below 1 - margin.
            m = Mode::kOptOutOff;
            ++s.optout_events;
        } else if ((m == Mode::kOptOutOn && z >= margin) ||
                   (m == Mode::kOptOutOff && z <= 1.0 - margin)) {
            m = Mode::kOff;
            b.lockout = lockout_steps;
        }
        if (m != b.mode) b.timer = 0;
        b.mode = m;

        const double pw = k.power_kw * 1e3;
        if (m != Mode::kOptOutOn) {
            s.p_max_w += pw * sustained_on_fraction(z, k.charge_gain);
            s.p_min_w -= pw * sustained_on_fraction(1.0 - z, k.discharge_gain);
        }
        if (m == Mode::kOff || m == Mode::kOptOutOff) {
            if (m == Mode::kOptOutOff) ++s.opted_out;
            if (b.lockout > 0) {
                --b.lockout;
            } else {
                const double zs = k.z_set;
                const double mu_c =
                    m == Mode::kOptOutOff ? 0.0 : charge_hazard_per_s(z, zs, mttr_s);
                const double mu_d = discharge_hazard_per_s(z, zs, mttr_s);
                s.ramp_up_w_per_s += pw * std::min(mu_c, 1.0 / dt_s);
                s.ramp_down_w_per_s += pw * std::min(mu_d, 1.0 / dt_s);
                b.req_budget -= static_cast<float>((mu_c + mu_d) * dt_s);
                if (b.req_budget <= 0.0f) {
                    core::RandomStream rng(seed, static_cast<std::uint32_t>(nw + j), step,
                                           core::RngPurpose::kRequest);
                    // One draw on the total hazard, then the direction in proportion to the
                    // two hazards: the merged process stays Poisson (docs/pem.md, "Request
                    // hazard").
                    const bool charge = std::isinf(mu_c) ||
                                        (!std::isinf(mu_d) && rng.uniform() * (mu_c + mu_d) < mu_c);
                    const auto kw = static_cast<float>(k.power_kw);
                    out.push_back({static_cast<std::uint32_t>(nw + j), charge ? kw : -kw});
                    b.req_budget = static_cast<float>(rng.exponential());
                }
            }
        } else if (m == Mode::kCharge || m == Mode::kOptOutOn) {
            s.p_on_w += pw;
            ++s.devices_on;
            if (m == Mode::kOptOutOn) {
                s.p_max_w += pw;
                s.p_min_w += pw;
                ++s.opted_out;
            } else {
                s.ramp_down_w_per_s += pw / (packet_steps * dt_s);
            }
        } else {  // discharging
            s.p_on_w -= pw;
            ++s.devices_on;
            s.ramp_up_w_per_s += pw / (packet_steps * dt_s);
        }
        s.e_j += (e1 - k.e_min_kwh) * 3.6e6;
        if constexpr (kRecord) {
            sums.add(terms);
            records[static_cast<std::size_t>(nw + j)] = terms;
        }
    }
    block = sums;
}

void Fleet::Impl::run_block(std::int64_t b,
                            double f_end,
                            double f_next,
                            const detail::StepContext& ctx) {
    const auto ub = static_cast<std::size_t>(b);
    StepSums& s = block_sums[ub];
    s = StepSums{};
    auto& out = block_requests[ub];
    out.clear();
    block_sessions[ub] = EvSessionTally{};
    // Blocks are numbered class by class; find this one's class and devices.
    const auto n = counts();
    int k = 0;
    for (; b >= blocks_of(n[static_cast<std::size_t>(k)]); ++k)
        b -= blocks_of(n[static_cast<std::size_t>(k)]);
    const std::int64_t lo = b * kBlock;
    const std::int64_t hi = std::min(n[static_cast<std::size_t>(k)], lo + kBlock);
    StepTerms* rec = record ? records.data() : nullptr;
    switch (static_cast<DeviceClass>(k)) {
        case DeviceClass::kWaterHeater:
            if (record)
                step_water_heaters<true>(lo, hi, s, out, f_end, f_next);
            else
                step_water_heaters<false>(lo, hi, s, out, f_end, f_next);
            break;
        case DeviceClass::kBattery:
            if (record)
                step_batteries<true>(lo, hi, s, out);
            else
                step_batteries<false>(lo, hi, s, out);
            break;
        case DeviceClass::kHeatPump:
            hp.step(lo, hi, ctx, s, out, rec);
            break;
        case DeviceClass::kEvCharger:
            ev.step(lo, hi, ctx, s, block_sessions[ub], out, rec);
            break;
    }
}

detail::StepContext Fleet::Impl::step_context() const {
    detail::StepContext c;
    c.seed = seed;
    c.step = step;
    c.dt_s = dt_s;
    c.clock_s = static_cast<double>(step) * dt_s;
    c.packet_steps = packet_steps;
    c.lockout_steps = lockout_steps;
    c.mttr_s = mttr_s;
    c.margin = margin;
    c.outdoor_c = outdoor_c(c.clock_s + 0.5 * dt_s);
    c.outdoor_next_c = outdoor_c(c.clock_s + 1.5 * dt_s);
    return c;
}

const FleetStepStats& Fleet::Impl::advance() {
    const double t_start = static_cast<double>(step) * dt_s;
    const double f_end = profile.cumulative(t_start + dt_s);
    // Mean profile multiplier over the next step, for the baseline forecast.
    const double f_next = (profile.cumulative(t_start + 2.0 * dt_s) - f_end) / dt_s;
    const detail::StepContext ctx = step_context();
    const auto nblocks = static_cast<std::size_t>(blocks());
    auto task = [&](std::size_t b) { run_block(static_cast<std::int64_t>(b), f_end, f_next, ctx); };
    if (pool != nullptr) {
        pool->parallel_for(nblocks, task);
    } else {
        for (std::size_t b = 0; b < nblocks; ++b) task(b);
    }
    // Integer sums: per class, then the fleet's as the sum of the classes, in any order.
    std::array<StepSums, kDeviceClasses> by_class;
    requests.clear();
    std::size_t b = 0;
    const auto n = counts();
    for (std::size_t k = 0; k < by_class.size(); ++k) {
        for (std::int64_t i = 0; i < blocks_of(n[k]); ++i, ++b) {
            by_class[k].add(block_sums[b]);
            requests.insert(requests.end(), block_requests[b].begin(), block_requests[b].end());
            sessions.add(block_sessions[b]);
        }
    }
    StepSums t;
    for (std::size_t k = 0; k < by_class.size(); ++k) {
        t.add(by_class[k]);
        set_stats_from_sums(by_class[k], &class_stats[k]);
    }
    ++step;
    set_stats_from_sums(t, &stats);
    stats.requests = static_cast<std::int64_t>(requests.size());
    ledger.grid_in_mwh += t.grid_in_j.mwh();
    ledger.standby_loss_mwh += t.standby_j.mwh();
    ledger.draw_mwh += t.draw_j.mwh();
    ledger.conversion_loss_mwh += t.conversion_j.mwh();
    return stats;
}

const FleetStepStats& Fleet::advance() {
    return impl_->advance();
}

}  // namespace packetgrid::pem
