// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/hub_registry.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "packetgrid/core/options.hpp"

namespace packetgrid::net::detail {

int packet_steps(const HubOptions& o) {
    return static_cast<int>(std::lround(o.packet_s / o.step_s));
}

pem::StepTerms expected_terms(const Device& d) {
    if (d.reported) return step_terms(d.status);
    pem::StepTerms t;
    if (d.packet) {
        t.p_w = (d.packet_mode == PacketMode::kCharge ? 1e3 : -1e3) * d.rating_kw;
        t.devices_on = 1;
    }
    return t;
}

pem::FleetStepStats stats_of(const HubSums& s) {
    pem::FleetStepStats stats;
    pem::set_stats_from_sums(s.sums, &stats);
    stats.e_capacity_mwh = s.e_cap.mwh();
    return stats;
}

bool plausible(const Device& d, const Status& s, double step_s, std::string* why) {
    const double w = d.rating_kw * 1e3 * (1.0 + 1e-9);
    const bool battery = d.kind == DeviceKind::kBattery;
    const double lo = battery ? -w : -1e-9 * w;
    auto fail = [&](const char* what) {
        *why = fmt::format("device {}: {} outside what it registered ({} kW {})", d.id, what,
                           d.rating_kw, to_string(d.kind));
        return false;
    };
    if (!battery && s.mode == DeviceMode::kDischarging) return fail("discharging");
    if (s.p_w < lo || s.p_w > w) return fail("p_w");
    if (s.p_max_w < lo || s.p_max_w > w || s.p_min_w < -w || s.p_min_w > w) return fail("a limit");
    if (std::abs(s.p_base_w) > 10.0 * w) return fail("p_base_w");
    if (s.ramp_up_w_per_s > w / step_s || s.ramp_down_w_per_s > w / step_s) return fail("a ramp");
    if (d.e_cap_j > 0.0 && std::abs(s.e_cap_j - d.e_cap_j) > 1e-9 * d.e_cap_j)
        return fail("e_cap_j");
    const double cap = std::max(d.e_cap_j, s.e_cap_j);
    if (std::abs(s.e_j) > 10.0 * cap + 1e-9) return fail("e_j");
    return true;
}

HubCore::HubCore(const HubOptions& o)
    : options(core::require_valid(o, "vpp server")),
      coordinator(o.coordinator, o.seed, packet_steps(o), o.step_s) {}

Registry::Registry(const HubOptions& o) : HubCore(o), credentials(o.credentials) {}

void Registry::refuse(ConnectionId c, const ProtocolError& e, Replies& out) {
    ++counters.errors;
    ++counters.errors_by_code[static_cast<int>(e.code)];
    out.emplace_back(c, e);
}

void Registry::end_packet(Device& d, std::int64_t HubCounters::*outcome) {
    if (!d.packet) return;
    d.packet = false;
    --counters.packets_active;
    ++(counters.*outcome);
    dirty.insert(slot(d));
}

Grant Registry::grant(Device& d, std::uint64_t seq, PacketMode mode, double t_s) {
    ++counters.grants;
    ++counters.packets_active;
    d.packet = true;
    d.packet_mode = mode;
    d.packet_start_s = t_s;
    d.packet_end_s = t_s + options.packet_s;
    dirty.insert(slot(d));
    return Grant{d.id, seq, mode, options.packet_s};
}

void Registry::expire_packets(double t_s) {
    for (auto& d : devices)
        if (d.packet && t_s >= d.packet_end_s) end_packet(d, &HubCounters::packets_completed);
}

void Registry::settle_packet(Device& d, const Status& s, double t_s) {
    if (!d.packet) return;
    if (s.mode == DeviceMode::kOptedOut)
        end_packet(d, &HubCounters::packets_opted_out);
    else if (s.mode == DeviceMode::kIdle)
        // Idle before its end (a tank that left its band, a lost packet on the device's
        // side) counts as cut short, like an opt-out.
        end_packet(d, t_s >= d.packet_end_s - 0.5 * options.step_s
                          ? &HubCounters::packets_completed
                          : &HubCounters::packets_opted_out);
}

bool Registry::admit(Device& d, double t_s) {
    const double rate = options.max_messages_per_device_s;
    const double burst = std::max(rate, 4.0);
    if (d.tokens < 0.0) d.tokens = burst, d.last_refill_s = t_s;
    d.tokens = std::min(burst, d.tokens + rate * std::max(0.0, t_s - d.last_refill_s));
    d.last_refill_s = t_s;
    if (d.tokens < 1.0) return false;
    d.tokens -= 1.0;
    return true;
}

void HubCore::publish(std::int64_t step,
                      const Period& period,
                      const pem::FleetStepStats& after,
                      std::int64_t missing) {
    published.push_back(
        {step,
         pem::fleet_report(before, after, period.p_ref_mw, options.offer_mw, period.requests,
                           period.grants, coordinator.peak_expiry_mw_per_s()),
         missing});
    ++counters.steps_published;
    if (missing > 0) {
        ++counters.steps_incomplete;
        counters.reports_missing += missing;
    }
}

}  // namespace packetgrid::net::detail
