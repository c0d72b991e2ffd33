// SPDX-License-Identifier: MIT
// The fleet's set-up (each device's parameters and initial state) and its per-device
// queries; the step itself is in fleet.cpp.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"
#include "packetgrid/core/rng.hpp"
#include "packetgrid/pem/detail/fleet_impl.hpp"

namespace packetgrid::pem {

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
        // The tank's parameters are stored in float; everything is derived from the stored
        // values so the model the fleet steps is exactly the one it books energy with.
        const double band_k = fahrenheit_delta_to_kelvin(2.0 * g.band_half_width_f);
        detail::TankGroup& tg = wh.groups.emplace_back();
        tg.capacity_j_per_k = static_cast<float>(gallons_to_heat_capacity_j_per_k(g.tank_gal));
        tg.power_w = static_cast<float>(g.power_kw * 1e3);
        tg.inlet_c = static_cast<float>(fahrenheit_to_celsius(g.inlet_f));
        tg.ambient_c = static_cast<float>(fahrenheit_to_celsius(g.ambient_f));
        tg.band_k = static_cast<float>(band_k);
        tg.inv_band_per_k = static_cast<float>(1.0 / band_k);
        tg.tinf_off_c = tg.ambient_c;
        for (std::int64_t k = 0; k < g.count; ++k, ++i) {
            core::RandomStream rng(seed, static_cast<std::uint32_t>(i), 0,
                                   core::RngPurpose::kInitialState);
            const double set_f =
                g.setpoint_mean_f + g.setpoint_sd_f * std::clamp(rng.normal(), -3.0, 3.0);
            const double ua_scale = std::clamp(1.0 + g.ua_spread * rng.normal(), 0.5, 1.5);
            const double gal_per_day = rng.uniform(g.draw_gal_per_day_min, g.draw_gal_per_day_max);
            const auto u = static_cast<std::size_t>(i);
            auto& c = wh.c[u];
            c.ua_w_per_k = static_cast<float>(btu_per_h_f_to_w_per_k(g.ua_btu_per_h_f) * ua_scale);
            // Capacity and UA as stored; power, inlet and ambient in double as given (the
            // drift bound and T_inf are computed from them, then stored in float).
            const TankParams p{tg.capacity_j_per_k, c.ua_w_per_k, g.power_kw * 1e3,
                               fahrenheit_to_celsius(g.inlet_f),
                               fahrenheit_to_celsius(g.ambient_f)};
            c.t_min_c = static_cast<float>(fahrenheit_to_celsius(set_f - g.band_half_width_f));
            c.gain = static_cast<float>(-std::expm1(-dt_s * p.ua_w_per_k / p.capacity_j_per_k));
            c.tinf_on_c = static_cast<float>(tg.ambient_c + p.power_w / p.ua_w_per_k);
            const double events_per_day = mean_event_gal > 0.0 ? gal_per_day / mean_event_gal : 0.0;
            wh.draw_gap_s[u] = events_per_day > 0.0 ? static_cast<float>(86400.0 / events_per_day)
                                                    : std::numeric_limits<float>::infinity();
            c.mean_draw_w_per_k = static_cast<float>(
                events_per_day / 86400.0 * gpm_to_heat_capacity_flow_w_per_k(mean_flow_gpm) *
                mean_duration_min * 60.0);
            // Largest one-step drift: the element's heating or the steepest cooling (standby
            // at the band top plus the strongest draw), whichever is larger.
            const double t_max_c = c.t_min_c + band_k;
            const double cool_w = p.ua_w_per_k * (t_max_c - p.ambient_c) +
                                  draw_models.back().flow_max_w_per_k * (t_max_c - p.inlet_c);
            c.tol_k = static_cast<float>(dt_s * std::max(p.power_w, cool_w) / p.capacity_j_per_k);
            wh.st[u].temp_c = c.t_min_c + band_k * rng.uniform();
            wh.st[u].req_budget = static_cast<float>(rng.exponential());
            wh.st[u].draw_next = wh.draw_gap_s[u] * rng.exponential();
            wh.st[u].group = static_cast<std::uint16_t>(gi);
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
            const double zs = bat.c[u].z_set;
            bat.c[u].charge_gain = packet_steps * dt_s / mttr_s * (zs / (1.0 - zs));
            bat.c[u].discharge_gain = packet_steps * dt_s / mttr_s * ((1.0 - zs) / zs);
            bat.c[u].tol_z = dt_s / 3600.0 * g.power_kw / band_kwh;
            bat.st[u].e_kwh = bat.c[u].e_min_kwh + band_kwh * rng.uniform(0.2, 0.8);
            bat.st[u].req_budget = static_cast<float>(rng.exponential());
        }
    }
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
        return im.wh.group_of(u).capacity_j_per_k * (im.wh.st[u].temp_c - im.wh.c[u].t_min_c);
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
            return im.wh.group_of(u).capacity_j_per_k * im.wh.group_of(u).band_k;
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
            return (im.wh.st[u].temp_c - im.wh.c[u].t_min_c) * im.wh.group_of(u).inv_band_per_k;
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
            r.rating_kw = im.wh.group_of(u).power_w * 1e-3;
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
