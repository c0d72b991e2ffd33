// SPDX-License-Identifier: MIT
// size-exception: the fleet's hot loops (the water-heater and battery steps, about 60 % of
// the time of a paper run) live in one translation unit with the arrays they stream and the
// helpers they inline; split across files, the helpers stop inlining into the loops
// (docs/benchmarks.md, "Fleet step").
#include "packetgrid/pem/fleet.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"
#include "packetgrid/core/rng.hpp"
#include "packetgrid/core/sim_time.hpp"
#include "packetgrid/pem/detail/device_step.hpp"
#include "packetgrid/pem/detail/ev_fleet.hpp"
#include "packetgrid/pem/detail/heat_pump_fleet.hpp"

namespace packetgrid::pem {

namespace {

// Devices per parallel task (the sums are integers, so any split gives the same bits).
constexpr std::int64_t kBlock = kFleetBlockDevices;

using detail::is_on;
using detail::term_sink;

std::int64_t blocks_of(std::int64_t devices) {
    return (devices + kBlock - 1) / kBlock;
}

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

// A tank's constants, read every step: one record per tank, so that the step streams one
// array of them instead of thirteen (more streams than the prefetchers follow).
struct TankConstants {
    float t_min_c, inv_band_per_k, gain, tinf_off_c, tinf_on_c;
    float capacity_j_per_k, ua_w_per_k, tol_k, mean_draw_w_per_k;
    float power_w, inlet_c, ambient_c, band_k;
};

// A tank's state, read and written every step, likewise in one record.
struct TankState {
    // In double: a step changes a tank by ~1e-4 K, below float resolution at 50 C.
    double temp_c = 0.0, draw_next = 0.0;
    float req_budget = 0.0f;
    // The running draw's heat-capacity flow: here, not in an array of its own, because the
    // few tanks drawing at a step are scattered and each such read missed the cache.
    float draw_w_per_k = 0.0f;
    std::int32_t timer = 0, lockout = 0, draw_steps_left = 0;
    Mode mode = Mode::kOff;
};

struct WaterHeaterArrays {
    // Parameters in float, which halves the bytes streamed per device-step.
    std::vector<TankState> st;
    std::vector<TankConstants> c;
    std::vector<float> draw_gap_s;
    std::vector<std::uint16_t> group;
    void resize(std::size_t n) {
        st.resize(n);
        c.resize(n);
        draw_gap_s.resize(n);
        group.resize(n);
    }
};

// A battery's constants and state, each in one record, as for the tanks.
struct BatteryConstants {
    double e_min_kwh = 0.0, inv_band_per_kwh = 0.0, tol_z = 0.0;
    float power_kw = 0.0f, eta_ch = 0.0f, eta_dis = 0.0f, z_set = 0.0f;
};

struct BatteryState {
    double e_kwh = 0.0;
    float req_budget = 0.0f;
    std::int32_t timer = 0, lockout = 0;
    Mode mode = Mode::kOff;
};

struct BatteryArrays {
    std::vector<BatteryConstants> c;
    std::vector<BatteryState> st;
    void resize(std::size_t n) {
        c.resize(n);
        st.resize(n);
    }
};

// Draw-event parameters of one water-heater group, in model units.
struct DrawModel {
    double flow_min_w_per_k, flow_max_w_per_k;
    double duration_median_s, duration_sigma;
};

}  // namespace

struct Fleet::Impl {
    FleetOptions options;
    std::uint64_t seed;
    core::ThreadPool* pool;
    DrawProfile profile;
    double clock_start_hour;  // time of day at the start of the clock
    double dt_s;
    int packet_steps;
    int lockout_steps;
    double mttr_s;
    double margin;
    std::int64_t burn_in_steps;
    std::uint64_t step = 0;  // steps simulated since the start of the burn-in
    std::int64_t nw = 0, nb = 0, nh = 0, ne = 0;
    WaterHeaterArrays wh;
    BatteryArrays bat;
    detail::HeatPumpFleet hp;
    detail::EvFleet ev;
    std::vector<DrawModel> draw_models;
    std::vector<StepSums> block_sums;
    bool record = false;
    std::vector<StepTerms> records;  // per device, when recording
    std::vector<std::vector<PacketRequest>> block_requests;
    std::vector<PacketRequest> requests;
    std::vector<EvSessionTally> block_sessions;
    EvSessionTally sessions;
    FleetStepStats stats;
    std::array<FleetStepStats, kDeviceClasses> class_stats;
    EnergyLedger ledger;

    Impl(const FleetOptions& o, std::uint64_t s, core::ThreadPool* p)
        : options(o),
          seed(s),
          pool(p),
          profile(o.draw_profile,
                  std::fmod(o.start_hour - std::fmod(o.burn_in_h, 24.0) + 48.0, 24.0)),
          clock_start_hour(std::fmod(o.start_hour - std::fmod(o.burn_in_h, 24.0) + 48.0, 24.0)),
          dt_s(o.device_step_s),
          packet_steps(static_cast<int>(std::llround(o.pem.packet_s / o.device_step_s))),
          lockout_steps(static_cast<int>(std::llround(o.pem.lockout_s / o.device_step_s))),
          mttr_s(o.pem.effective_mttr_s()),
          margin(o.pem.reentry_margin),
          burn_in_steps(o.burn_in_steps()) {}

    std::array<std::int64_t, kDeviceClasses> counts() const { return {nw, nb, nh, ne}; }
    std::int64_t blocks() const {
        std::int64_t n = 0;
        for (const auto c : counts()) n += blocks_of(c);
        return n;
    }
    // Outdoor temperature at a time of the clock: the hourly profile, linear in between.
    double outdoor_c(double clock_s) const {
        const double hour = std::fmod(clock_start_hour + clock_s / 3600.0, 24.0);
        const auto i = static_cast<std::size_t>(hour);
        const auto& f = options.outdoor_temp_f;
        const double frac = hour - static_cast<double>(i);
        return fahrenheit_to_celsius(f[i % 24] + frac * (f[(i + 1) % 24] - f[i % 24]));
    }
    detail::StepContext step_context() const;
    // A device's class and its index among its class.
    std::pair<DeviceClass, std::size_t> locate(std::int64_t d) const {
        const auto n = counts();
        int k = 0;
        while (k + 1 < kDeviceClasses && d >= n[static_cast<std::size_t>(k)])
            d -= n[static_cast<std::size_t>(k++)];
        return {static_cast<DeviceClass>(k), static_cast<std::size_t>(d)};
    }

    void init_water_heaters();
    void init_batteries();
    void run_block(std::int64_t b, double f_end, double f_next, const detail::StepContext& ctx);
    template <bool kRecord>
    void step_water_heaters(std::int64_t lo,
                            std::int64_t hi,
                            StepSums& block,
                            std::vector<PacketRequest>& out,
                            double f_end,
                            double f_next);
    template <bool kRecord>
    void step_batteries(std::int64_t lo,
                        std::int64_t hi,
                        StepSums& block,
                        std::vector<PacketRequest>& out);
    void start_draw(std::int64_t i, core::RandomStream& rng);
    double draw_duration_s(std::int64_t i, core::RandomStream& rng) const;
    const FleetStepStats& advance();

    // Fraction of time a device at state z would run charge packets if every one of its
    // charge requests were granted: a renewal cycle of a mean wait 1/mu_c and a packet of
    // length delta gives delta mu_c / (1 + delta mu_c). Summed over the fleet it is the
    // charge power the fleet can sustain now (not the instantaneous "everything on", which
    // request arrivals cannot reach); it shrinks as the fleet fills (docs/pem.md).
    double sustained_on_fraction(double z, double z_set) const {
        return renewal_on_fraction(z, charge_hazard_per_s(z, z_set, mttr_s));
    }
    // The same from a hazard already computed (the water-heater loop shares its division).
    double renewal_on_fraction(double z, double mu) const {
        return detail::renewal_on_fraction(z, mu, packet_steps * dt_s);
    }
};

void Fleet::Impl::init_water_heaters() {
    wh.resize(static_cast<std::size_t>(nw));
    std::int64_t i = 0;
    for (std::size_t gi = 0; gi < options.water_heaters.size(); ++gi) {
        const auto& g = options.water_heaters[gi];
        const double mean_flow_gpm = 0.5 * (g.draw_flow_gpm_min + g.draw_flow_gpm_max);
        const double mean_duration_min =
            g.draw_duration_median_min *
            std::exp(0.5 * g.draw_duration_sigma * g.draw_duration_sigma);
        const double mean_event_gal = mean_flow_gpm * mean_duration_min;
        draw_models.push_back({gpm_to_heat_capacity_flow_w_per_k(g.draw_flow_gpm_min),
                               gpm_to_heat_capacity_flow_w_per_k(g.draw_flow_gpm_max),
                               g.draw_duration_median_min * 60.0, g.draw_duration_sigma});
        for (std::int64_t k = 0; k < g.count; ++k, ++i) {
            core::RandomStream rng(seed, static_cast<std::uint32_t>(i), 0,
                                   core::RngPurpose::kInitialState);
            const double set_f =
                g.setpoint_mean_f + g.setpoint_sd_f * std::clamp(rng.normal(), -3.0, 3.0);
            const double ua_scale = std::clamp(1.0 + g.ua_spread * rng.normal(), 0.5, 1.5);
            const double gal_per_day = rng.uniform(g.draw_gal_per_day_min, g.draw_gal_per_day_max);
            const auto u = static_cast<std::size_t>(i);
            TankParams p{gallons_to_heat_capacity_j_per_k(g.tank_gal),
                         btu_per_h_f_to_w_per_k(g.ua_btu_per_h_f) * ua_scale, g.power_kw * 1e3,
                         fahrenheit_to_celsius(g.inlet_f), fahrenheit_to_celsius(g.ambient_f)};
            // The tank's parameters are stored in float; derive everything from the stored
            // values so the model the fleet steps is exactly the one it books energy with.
            wh.c[u].capacity_j_per_k = static_cast<float>(p.capacity_j_per_k);
            wh.c[u].ua_w_per_k = static_cast<float>(p.ua_w_per_k);
            p.capacity_j_per_k = wh.c[u].capacity_j_per_k;
            p.ua_w_per_k = wh.c[u].ua_w_per_k;
            wh.c[u].power_w = static_cast<float>(p.power_w);
            wh.c[u].inlet_c = static_cast<float>(p.inlet_c);
            wh.c[u].ambient_c = static_cast<float>(p.ambient_c);
            const double band_k = fahrenheit_delta_to_kelvin(2.0 * g.band_half_width_f);
            wh.c[u].band_k = static_cast<float>(band_k);
            wh.c[u].t_min_c =
                static_cast<float>(fahrenheit_to_celsius(set_f - g.band_half_width_f));
            wh.c[u].inv_band_per_k = static_cast<float>(1.0 / band_k);
            wh.c[u].gain =
                static_cast<float>(-std::expm1(-dt_s * p.ua_w_per_k / p.capacity_j_per_k));
            wh.c[u].tinf_off_c = wh.c[u].ambient_c;
            wh.c[u].tinf_on_c = static_cast<float>(wh.c[u].ambient_c + p.power_w / p.ua_w_per_k);
            const double events_per_day = mean_event_gal > 0.0 ? gal_per_day / mean_event_gal : 0.0;
            wh.draw_gap_s[u] = events_per_day > 0.0 ? static_cast<float>(86400.0 / events_per_day)
                                                    : std::numeric_limits<float>::infinity();
            wh.c[u].mean_draw_w_per_k = static_cast<float>(
                events_per_day / 86400.0 * gpm_to_heat_capacity_flow_w_per_k(mean_flow_gpm) *
                mean_duration_min * 60.0);
            // Largest one-step drift: the element's heating or the steepest cooling (standby
            // at the band top plus the strongest draw), whichever is larger.
            const double t_max_c = wh.c[u].t_min_c + band_k;
            const double cool_w = p.ua_w_per_k * (t_max_c - p.ambient_c) +
                                  draw_models.back().flow_max_w_per_k * (t_max_c - p.inlet_c);
            wh.c[u].tol_k =
                static_cast<float>(dt_s * std::max(p.power_w, cool_w) / p.capacity_j_per_k);
            wh.st[u].temp_c = wh.c[u].t_min_c + band_k * rng.uniform();
            wh.st[u].req_budget = static_cast<float>(rng.exponential());
            wh.st[u].draw_next = wh.draw_gap_s[u] * rng.exponential();
            wh.group[u] = static_cast<std::uint16_t>(gi);
        }
    }
}

void Fleet::Impl::init_batteries() {
    bat.resize(static_cast<std::size_t>(nb));
    std::int64_t j = 0;
    for (const auto& g : options.batteries) {
        for (std::int64_t k = 0; k < g.count; ++k, ++j) {
            const auto u = static_cast<std::size_t>(j);
            core::RandomStream rng(seed, static_cast<std::uint32_t>(nw + j), 0,
                                   core::RngPurpose::kInitialState);
            const double band_kwh = g.capacity_kwh * (g.soc_max - g.soc_min);
            bat.c[u].e_min_kwh = g.capacity_kwh * g.soc_min;
            bat.c[u].inv_band_per_kwh = 1.0 / band_kwh;
            bat.c[u].power_kw = static_cast<float>(g.power_kw);
            bat.c[u].eta_ch = static_cast<float>(g.eta_ch);
            bat.c[u].eta_dis = static_cast<float>(g.eta_dis);
            bat.c[u].z_set = static_cast<float>((g.soc_set - g.soc_min) / (g.soc_max - g.soc_min));
            bat.c[u].tol_z = dt_s / 3600.0 * g.power_kw / band_kwh;
            bat.st[u].e_kwh = bat.c[u].e_min_kwh + band_kwh * rng.uniform(0.2, 0.8);
            bat.st[u].req_budget = static_cast<float>(rng.exponential());
        }
    }
}

double Fleet::Impl::draw_duration_s(std::int64_t i, core::RandomStream& rng) const {
    const auto& m = draw_models[wh.group[static_cast<std::size_t>(i)]];
    return rng.lognormal(m.duration_median_s, m.duration_sigma);
}

void Fleet::Impl::start_draw(std::int64_t i, core::RandomStream& rng) {
    const auto u = static_cast<std::size_t>(i);
    const auto& m = draw_models[wh.group[u]];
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
        Mode m = st.mode;
        const bool on = is_on(m);
        const double t0 = st.temp_c;
        const double p_w = on ? c.power_w : 0.0;
        double t1;
        if (st.draw_steps_left > 0) {
            const TankParams p{c.capacity_j_per_k, c.ua_w_per_k, c.power_w, c.inlet_c, c.ambient_c};
            const TankStep r = advance_tank(p, t0, on, st.draw_w_per_k, dt_s);
            t1 = r.temp_c;
            --st.draw_steps_left;
            const double draw_j = st.draw_w_per_k * (r.mean_temp_c - c.inlet_c) * dt_s;
            s.draw_j += draw_j;
            s.standby_j += p_w * dt_s - c.capacity_j_per_k * (t1 - t0) - draw_j;
        } else {
            // Exact exponential step written as T + (T_inf - T)(1 - e^(-dt/tau)), the gain
            // held in float: its relative error (6e-8) is that of the tiny change, not of T.
            const double tinf = on ? c.tinf_on_c : c.tinf_off_c;
            t1 = t0 + (tinf - t0) * static_cast<double>(c.gain);
            s.standby_j += p_w * dt_s - c.capacity_j_per_k * (t1 - t0);
        }
        st.temp_c = t1;
        s.p_w += p_w;
        s.grid_in_j += p_w * dt_s;

        const double band = c.band_k;
        const double below = c.t_min_c - t1;
        if (below > c.tol_k) {
            on ? ++s.draw_excursions : ++s.qos_violations;
        } else if (-below - band > c.tol_k && on) {
            ++s.qos_violations;
        }

        if (m == Mode::kCharge && --st.timer == 0) {
            m = Mode::kOff;
            st.lockout = lockout_steps;
            ++s.expiries;
        }
        const double z = (t1 - c.t_min_c) * c.inv_band_per_k;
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

        const double pw = c.power_w;
        // Charge hazard at this z (set-point z = 1/2) for the request draw, and the renewal
        // fraction delta mu / (1 + delta mu) written as a / (z + a), a = delta rate (1 - z):
        // two divisions that both start from z, not one waiting on the other (the chain was
        // the loop's longest, docs/benchmarks.md "Fleet step").
        const double mu = z <= 0.0   ? std::numeric_limits<double>::infinity()
                          : z >= 1.0 ? 0.0
                                     : (1.0 - z) / z * rate;
        if (m == Mode::kCharge || m == Mode::kOff) {
            const double a = (1.0 - z) * packet_rate;
            s.p_max_w += pw * (z <= 0.0 ? 1.0 : z >= 1.0 ? 0.0 : a / (z + a));
        }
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
        } else if (m == Mode::kCharge) {
            s.p_on_w += pw;
            ++s.devices_on;
            s.ramp_down_w_per_s += pw / (packet_steps * dt_s);
        } else if (m == Mode::kOptOutOn) {
            s.p_max_w += pw;
            s.p_min_w += pw;
            s.p_on_w += pw;
            ++s.devices_on;
            ++s.opted_out;
        } else {
            ++s.opted_out;
        }
        s.e_j += c.capacity_j_per_k * (t1 - c.t_min_c);
        s.p_base_w +=
            tank_baseline_w(c.ua_w_per_k, t1, c.ambient_c, f_next, c.mean_draw_w_per_k, c.inlet_c);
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
            s.p_max_w += pw * sustained_on_fraction(z, k.z_set);
            s.p_min_w -= pw * sustained_on_fraction(1.0 - z, 1.0 - k.z_set);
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

Fleet::Fleet(const FleetOptions& options, std::uint64_t seed, core::ThreadPool* pool) {
    impl_ = std::make_unique<Impl>(core::require_valid(options, "fleet"), seed, pool);
    auto& im = *impl_;
    for (const auto& g : options.water_heaters) im.nw += g.count;
    for (const auto& g : options.batteries) im.nb += g.count;
    for (const auto& g : options.heat_pumps) im.nh += g.count;
    for (const auto& g : options.ev_chargers) im.ne += g.count;
    im.init_water_heaters();
    im.init_batteries();
    im.hp.init(options.heat_pumps, seed, static_cast<std::uint32_t>(im.nw + im.nb), im.dt_s);
    im.ev.init(options.ev_chargers, seed, static_cast<std::uint32_t>(im.nw + im.nb + im.nh),
               im.clock_start_hour);
    const auto nblocks = static_cast<std::size_t>(im.blocks());
    im.block_sums.resize(nblocks);
    im.block_requests.resize(nblocks);
    im.block_sessions.resize(nblocks);
    // Rounded per device like the step sums, so that a server summing the same capacities
    // from its devices' reports gets the same bits. The state is the initial one, before
    // any step.
    std::array<FixedEnergy, kDeviceClasses> e_cap, e;
    for (int k = 0; k < kDeviceClasses; ++k) {
        const auto c = static_cast<DeviceClass>(k);
        const std::int64_t first = class_first_device(c);
        for (std::int64_t d = first; d < first + class_count(c); ++d) {
            e_cap[static_cast<std::size_t>(k)] += e_capacity_j(d);
            e[static_cast<std::size_t>(k)] += energy_j(d);
        }
    }
    FixedEnergy cap_total, e_total;
    for (std::size_t k = 0; k < e.size(); ++k) {
        cap_total += e_cap[k];
        e_total += e[k];
        im.class_stats[k].e_capacity_mwh = e_cap[k].mwh();
        im.class_stats[k].e_mwh = e[k].mwh();
    }
    im.stats.e_capacity_mwh = cap_total.mwh();
    im.stats.e_mwh = e_total.mwh();
}

double Fleet::energy_j(std::int64_t d) const {
    const auto& im = *impl_;
    if (d < im.nw) {
        const auto u = static_cast<std::size_t>(d);
        return im.wh.c[u].capacity_j_per_k * (im.wh.st[u].temp_c - im.wh.c[u].t_min_c);
    }
    d -= im.nw;
    if (d < im.nb) {
        const auto u = static_cast<std::size_t>(d);
        return (im.bat.st[u].e_kwh - im.bat.c[u].e_min_kwh) * 3.6e6;
    }
    d -= im.nb;
    if (d < im.nh) return im.hp.e_j(d);
    return im.ev.e_j(d - im.nh, static_cast<double>(im.step) * im.dt_s);
}

std::int64_t Fleet::class_count(DeviceClass c) const {
    return impl_->counts()[static_cast<std::size_t>(c)];
}

std::int64_t Fleet::class_first_device(DeviceClass c) const {
    std::int64_t first = 0;
    for (int k = 0; k < static_cast<int>(c); ++k)
        first += impl_->counts()[static_cast<std::size_t>(k)];
    return first;
}

const FleetStepStats& Fleet::class_stats(DeviceClass c) const {
    return impl_->class_stats[static_cast<std::size_t>(c)];
}

const EvSessionTally& Fleet::ev_sessions() const {
    return impl_->sessions;
}

const EvSession& Fleet::ev_session(std::int64_t d) const {
    const auto [c, u] = impl_->locate(d);
    if (c != DeviceClass::kEvCharger)
        throw core::ConfigError("fleet: device " + std::to_string(d) + " is not an EV charger");
    return impl_->ev.session(static_cast<std::int64_t>(u));
}

bool Fleet::ev_plugged(std::int64_t d) const {
    const auto [c, u] = impl_->locate(d);
    return c == DeviceClass::kEvCharger && impl_->ev.plugged(static_cast<std::int64_t>(u));
}

Fleet::~Fleet() = default;
Fleet::Fleet(Fleet&&) noexcept = default;
Fleet& Fleet::operator=(Fleet&&) noexcept = default;

const FleetStepStats& Fleet::advance() {
    return impl_->advance();
}

void Fleet::record_devices(bool on) {
    impl_->record = on;
    impl_->records.assign(on ? static_cast<std::size_t>(size()) : 0, StepTerms{});
}

std::span<const StepTerms> Fleet::device_records() const {
    return impl_->records;
}

double Fleet::e_capacity_j(std::int64_t d) const {
    const auto& im = *impl_;
    const auto [c, u] = im.locate(d);
    switch (c) {
        case DeviceClass::kWaterHeater:
            return im.wh.c[u].capacity_j_per_k * im.wh.c[u].band_k;
        case DeviceClass::kBattery:
            return 3.6e6 / im.bat.c[u].inv_band_per_kwh;
        case DeviceClass::kHeatPump:
            return im.hp.e_capacity_j(static_cast<std::int64_t>(u));
        case DeviceClass::kEvCharger:
            break;
    }
    return im.ev.e_capacity_j(static_cast<std::int64_t>(u));
}

std::span<const PacketRequest> Fleet::requests() const {
    return impl_->requests;
}

void Fleet::apply_grants(std::span<const std::uint8_t> granted) {
    auto& im = *impl_;
    const std::size_t n = std::min(granted.size(), im.requests.size());
    for (std::size_t k = 0; k < n; ++k) {
        if (granted[k] == 0) continue;
        const PacketRequest& r = im.requests[k];
        const auto [c, u] = im.locate(r.device);
        const auto su = static_cast<std::int64_t>(u);
        if (c == DeviceClass::kWaterHeater) {
            if (im.wh.st[u].mode != Mode::kOff) continue;
            im.wh.st[u].mode = Mode::kCharge;
            im.wh.st[u].timer = im.packet_steps;
        } else if (c == DeviceClass::kBattery) {
            const bool may_discharge = im.bat.st[u].mode == Mode::kOptOutOff && r.power_kw < 0;
            if (im.bat.st[u].mode != Mode::kOff && !may_discharge) continue;
            im.bat.st[u].mode = r.power_kw > 0 ? Mode::kCharge : Mode::kDischarge;
            im.bat.st[u].timer = im.packet_steps;
        } else if (c == DeviceClass::kHeatPump) {
            im.hp.grant(su, im.packet_steps);
        } else {
            im.ev.grant(su, im.packet_steps);
        }
    }
}

std::int64_t Fleet::size() const {
    return impl_->nw + impl_->nb + impl_->nh + impl_->ne;
}
std::int64_t Fleet::water_heater_count() const {
    return impl_->nw;
}
double Fleet::time_s() const {
    return static_cast<double>(static_cast<std::int64_t>(impl_->step) - impl_->burn_in_steps) *
           impl_->dt_s;
}
double Fleet::device_step_s() const {
    return impl_->dt_s;
}
std::int64_t Fleet::burn_in_steps() const {
    return impl_->burn_in_steps;
}
std::int64_t Fleet::steps_done() const {
    return static_cast<std::int64_t>(impl_->step);
}
int Fleet::packet_steps() const {
    return impl_->packet_steps;
}
const FleetStepStats& Fleet::last_stats() const {
    return impl_->stats;
}
const EnergyLedger& Fleet::energy() const {
    return impl_->ledger;
}

Mode Fleet::mode(std::int64_t d) const {
    const auto& im = *impl_;
    const auto [c, u] = im.locate(d);
    switch (c) {
        case DeviceClass::kWaterHeater:
            return im.wh.st[u].mode;
        case DeviceClass::kBattery:
            return im.bat.st[u].mode;
        case DeviceClass::kHeatPump:
            return im.hp.mode(static_cast<std::int64_t>(u));
        case DeviceClass::kEvCharger:
            break;
    }
    return im.ev.mode(static_cast<std::int64_t>(u));
}

double Fleet::z(std::int64_t d) const {
    const auto& im = *impl_;
    const auto [c, u] = im.locate(d);
    switch (c) {
        case DeviceClass::kWaterHeater:
            return (im.wh.st[u].temp_c - im.wh.c[u].t_min_c) * im.wh.c[u].inv_band_per_k;
        case DeviceClass::kBattery:
            return (im.bat.st[u].e_kwh - im.bat.c[u].e_min_kwh) * im.bat.c[u].inv_band_per_kwh;
        case DeviceClass::kHeatPump:
            return im.hp.z(static_cast<std::int64_t>(u));
        case DeviceClass::kEvCharger:
            break;
    }
    return im.ev.z(static_cast<std::int64_t>(u), static_cast<double>(im.step) * im.dt_s);
}

double Fleet::temperature_f(std::int64_t d) const {
    const auto& im = *impl_;
    const auto [c, u] = im.locate(d);
    if (c == DeviceClass::kWaterHeater) return celsius_to_fahrenheit(im.wh.st[u].temp_c);
    if (c == DeviceClass::kHeatPump)
        return celsius_to_fahrenheit(im.hp.air_c(static_cast<std::int64_t>(u)));
    return std::numeric_limits<double>::quiet_NaN();
}

DeviceReading Fleet::device(std::int64_t d) const {
    const auto& im = *impl_;
    const auto [c, u] = im.locate(d);
    DeviceReading r;
    r.device_class = c;
    // The same expressions as the packet requests' powers (PacketRequest::power_kw).
    switch (c) {
        case DeviceClass::kWaterHeater:
            r.rating_kw = im.wh.c[u].power_w * 1e-3;
            break;
        case DeviceClass::kBattery:
            r.rating_kw = im.bat.c[u].power_kw;
            break;
        case DeviceClass::kHeatPump:
            r.rating_kw = im.hp.power_kw(static_cast<std::int64_t>(u));
            break;
        case DeviceClass::kEvCharger:
            r.rating_kw = im.ev.power_kw(static_cast<std::int64_t>(u));
            break;
    }
    return r;
}

}  // namespace packetgrid::pem
