// SPDX-License-Identifier: MIT
#include <cmath>
#include <limits>
#include <utility>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"
#include "packetgrid/core/sim_time.hpp"
#include "packetgrid/pem/fleet.hpp"

namespace packetgrid::pem {

const char* to_string(DeviceClass c) {
    return core::enum_name(core::EnumNames<DeviceClass>(kDeviceClassNames), c);
}

std::vector<double> default_outdoor_temp_f() {
    return {30, 29, 28, 27, 27, 26, 26, 27, 29, 32, 35, 38,
            40, 41, 42, 42, 41, 39, 37, 35, 34, 33, 32, 31};
}

std::int64_t FleetOptions::device_count() const {
    std::int64_t n = 0;
    for (const auto& g : water_heaters) n += g.count;
    for (const auto& g : batteries) n += g.count;
    for (const auto& g : heat_pumps) n += g.count;
    for (const auto& g : ev_chargers) n += g.count;
    return n;
}

std::int64_t FleetOptions::burn_in_steps() const {
    return std::llround(burn_in_h * 3600.0 / device_step_s);
}

bool FleetOptions::is_valid(core::Refusal* why) const {
    if (!core::check_rules(*this, why) || !pem.is_valid(why)) return false;
    PG_CHECK_OPTION(why, device_step_s,
                    core::is_whole_us(device_step_s) && device_step_s <= 3600.0);
    const double packet_steps = pem.packet_s / device_step_s;
    if (std::abs(packet_steps - std::round(packet_steps)) > 1e-9 || packet_steps < 1.0)
        return core::refuse(why, "packet_s", pem.packet_s,
                            "packet_s a whole multiple of device_step_s");
    const double lockout_steps = pem.lockout_s / device_step_s;
    if (std::abs(lockout_steps - std::round(lockout_steps)) > 1e-9)
        return core::refuse(why, "lockout_s", pem.lockout_s,
                            "lockout_s a whole multiple of device_step_s");
    PG_CHECK_OPTION(why, start_hour, start_hour >= 0.0 && start_hour < 24.0);
    const auto n_devices = device_count();
    if (n_devices <= 0)
        return core::refuse(why, "devices", n_devices, "a fleet has at least one device");
    if (n_devices > std::numeric_limits<std::uint32_t>::max() / 2)
        return core::refuse(why, "devices", n_devices, "at most 2^31 devices per fleet");
    for (const auto& g : water_heaters)
        if (!g.is_valid(why)) return false;
    for (const auto& g : batteries)
        if (!g.is_valid(why)) return false;
    for (const auto& g : heat_pumps) {
        if (!g.is_valid(why)) return false;
        for (const auto& [key, s] : {std::pair{"min_on_s", g.min_on_s}, {"min_off_s", g.min_off_s}})
            if (std::abs(s / device_step_s - std::round(s / device_step_s)) > 1e-9)
                return core::refuse(why, key, s, "a whole multiple of device_step_s");
        // A granted packet is never cut short by the compressor's protection.
        if (g.min_on_s > pem.packet_s)
            return core::refuse(why, "min_on_s", g.min_on_s, "at most packet_s");
    }
    for (const auto& g : ev_chargers) {
        if (!g.is_valid(why)) return false;
        // A car plugged in between two steps starts charging at the next: its dwell of an
        // hour or more keeps a step or more of slack (ev_session caps its need at 90 %).
        if (device_step_s > 360.0)
            return core::refuse(why, "device_step_s", device_step_s,
                                "at most 360 s with EV chargers (a tenth of the shortest dwell)");
    }
    // The step sums are int64 in uW and mJ (step_sums.hpp). Bound the rated power and the
    // band energy so that every sum keeps a factor of 9 of headroom (a baseline forecast or
    // an energy beyond its band stays within it).
    double rated_w = 0.0, band_j = 0.0;
    for (const auto& g : water_heaters) {
        rated_w += static_cast<double>(g.count) * g.power_kw * 1e3;
        band_j += static_cast<double>(g.count) * gallons_to_heat_capacity_j_per_k(g.tank_gal) *
                  fahrenheit_delta_to_kelvin(2.0 * g.band_half_width_f);
    }
    for (const auto& g : batteries) {
        rated_w += static_cast<double>(g.count) * g.power_kw * 1e3;
        band_j += static_cast<double>(g.count) * g.capacity_kwh * 3.6e6;
    }
    for (const auto& g : heat_pumps) {
        rated_w += static_cast<double>(g.count) * g.power_kw * 1e3;
        band_j += static_cast<double>(g.count) *
                  btu_per_f_to_j_per_k(g.air_capacity_btu_per_f + g.mass_capacity_btu_per_f) *
                  fahrenheit_delta_to_kelvin(2.0 * g.band_half_width_f) / g.cop;
    }
    for (const auto& g : ev_chargers) {
        rated_w += static_cast<double>(g.count) * g.power_kw * 1e3;
        band_j += static_cast<double>(g.count) * g.energy_max_kwh * 3.6e6;
    }
    if (rated_w * kFixedPerW > 1e18)
        return core::refuse(why, "devices", rated_w * 1e-9,
                            "at most 1,000 GW of rated power per fleet (GW given)");
    if (band_j * kFixedPerJ > 1e18)
        return core::refuse(why, "devices", band_j / 3.6e12,
                            "at most 278 GWh of band energy per fleet (GWh given)");
    return true;
}

}  // namespace packetgrid::pem
