// SPDX-License-Identifier: MIT
#pragma once

// The fleet's internals, shared by its hot loops (fleet.cpp) and its set-up and per-device
// queries (fleet_devices.cpp).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "packetgrid/core/rng.hpp"
#include "packetgrid/pem/detail/device_step.hpp"
#include "packetgrid/pem/detail/ev_fleet.hpp"
#include "packetgrid/pem/detail/heat_pump_fleet.hpp"
#include "packetgrid/pem/fleet.hpp"

namespace packetgrid::pem {

namespace detail {

// Devices per parallel task (the sums are integers, so any split gives the same bits).
inline constexpr std::int64_t kBlock = kFleetBlockDevices;

inline std::int64_t blocks_of(std::int64_t devices) {
    return (devices + kBlock - 1) / kBlock;
}

// A tank's own constants, read every step: one record per tank, so that the step streams
// one array of them instead of one per constant (more streams than the prefetchers follow).
struct TankConstants {
    float t_min_c, gain, tinf_on_c, ua_w_per_k, tol_k, mean_draw_w_per_k;
};

// The constants a tank shares with its group, in a table of a few entries that stays in
// cache: 28 bytes a tank does not stream (its group index rides in the state's padding).
struct TankGroup {
    float inv_band_per_k, tinf_off_c, capacity_j_per_k, power_w, inlet_c, ambient_c, band_k;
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
    std::uint16_t group = 0;
};

struct WaterHeaterArrays {
    // Parameters in float, which halves the bytes streamed per device-step.
    std::vector<TankState> st;
    std::vector<TankConstants> c;
    std::vector<TankGroup> groups;
    std::vector<float> draw_gap_s;
    void resize(std::size_t n) {
        st.resize(n);
        c.resize(n);
        draw_gap_s.resize(n);
    }
    const TankGroup& group_of(std::size_t u) const { return groups[st[u].group]; }
};

// A battery's constants and state, each in one record, as for the tanks.
struct BatteryConstants {
    double e_min_kwh = 0.0, inv_band_per_kwh = 0.0, tol_z = 0.0;
    // delta / M x z_set / (1 - z_set) and its mirror: the renewal fractions of the two
    // directions as a / (z + a) without a hazard's division first (docs/benchmarks.md).
    double charge_gain = 0.0, discharge_gain = 0.0;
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

}  // namespace detail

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
    detail::WaterHeaterArrays wh;
    detail::BatteryArrays bat;
    detail::HeatPumpFleet hp;
    detail::EvFleet ev;
    std::vector<detail::DrawModel> draw_models;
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
        for (const auto c : counts()) n += detail::blocks_of(c);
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

    // Fraction of time a battery at state x (z charging, 1 - z discharging) would run
    // packets in that direction if every request were granted: a renewal cycle of a mean
    // wait 1/mu and a packet of length delta gives delta mu / (1 + delta mu), written as
    // a / (x + a), a = g (1 - x) with the battery's gain g = delta mu(x) x / (1 - x), so that
    // no hazard's division comes first. Summed over the fleet it is the power the fleet can
    // sustain now (not the instantaneous "everything on", which request arrivals cannot
    // reach); it shrinks as the fleet fills (docs/pem.md).
    static double sustained_on_fraction(double x, double gain) {
        if (x <= 0.0) return 1.0;
        if (x >= 1.0) return 0.0;
        const double a = gain * (1.0 - x);
        return a / (x + a);
    }
};

}  // namespace packetgrid::pem
