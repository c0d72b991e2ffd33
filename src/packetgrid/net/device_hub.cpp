// SPDX-License-Identifier: MIT
#include "packetgrid/net/device_hub.hpp"

#include <fmt/format.h>

#include <cmath>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"

namespace packetgrid::net {

bool DeviceHubOptions::is_valid(std::string* why) const {
    PG_CHECK_OPTION(why, vpp, !vpp.empty() && vpp.size() <= 64);
    PG_CHECK_OPTION(why, step_s, step_s > 0.0 && step_s <= 3600.0);
    PG_CHECK_OPTION(why, packet_s, packet_s >= step_s && packet_s <= 86400.0);
    PG_CHECK_OPTION(why, max_devices, max_devices > 0);
    return coordinator.is_valid(why);
}

namespace {
DeviceHubOptions checked(const DeviceHubOptions& o) {
    std::string why;
    if (!o.is_valid(&why)) throw core::ConfigError("vpp server: " + why);
    return o;
}
int packet_steps(const DeviceHubOptions& o) {
    return static_cast<int>(std::lround(o.packet_s / o.step_s));
}
}  // namespace

DeviceHub::DeviceHub(const DeviceHubOptions& options)
    : options_(checked(options)),
      coordinator_(options.coordinator, options.seed, packet_steps(options), options.step_s) {
    begin_period(0.0);
}

void DeviceHub::refuse(const ProtocolError& e, std::vector<ServerMessage>& replies) {
    ++counters_.errors;
    ++counters_.errors_by_code[static_cast<int>(e.code)];
    replies.emplace_back(e);
}

bool DeviceHub::check_sequence(Device& d,
                               std::uint32_t id,
                               std::uint64_t seq,
                               std::vector<ServerMessage>& replies) {
    if (d.has_seq && seq <= d.last_seq) {
        refuse({ErrorCode::kReplayedSequence,
                fmt::format("sequence {} is not above the device's last, {}", seq, d.last_seq), id,
                static_cast<std::int64_t>(seq)},
               replies);
        return false;
    }
    d.last_seq = seq;
    d.has_seq = true;
    return true;
}

void DeviceHub::end_packet(Device& d, std::int64_t HubCounters::*outcome) {
    if (!d.packet) return;
    d.packet = false;
    --counters_.packets_active;
    ++(counters_.*outcome);
}

void DeviceHub::handle(ConnectionId c,
                       const DeviceMessage& m,
                       double t_s,
                       std::vector<ServerMessage>& replies) {
    if (std::holds_alternative<Heartbeat>(m)) {
        replies.emplace_back(HeartbeatAck{t_s});
        return;
    }
    if (const auto* h = std::get_if<Hello>(&m)) {
        ++counters_.hellos;
        if (!options_.device_token.empty() && h->token != options_.device_token) {
            refuse({ErrorCode::kUnauthorized, "hello without the right device token", h->device},
                   replies);
            return;
        }
        auto it = devices_.find(h->device);
        if (it != devices_.end() && it->second.online && it->second.connection != c) {
            refuse({ErrorCode::kDuplicateDevice,
                    fmt::format("device {} is live on another connection", h->device), h->device},
                   replies);
            return;
        }
        if (it == devices_.end()) {
            if (devices_.size() >= options_.max_devices) {
                refuse({ErrorCode::kTooLarge,
                        fmt::format("the VPP takes at most {} devices", options_.max_devices),
                        h->device},
                       replies);
                return;
            }
            it = devices_.emplace(h->device, Device{}).first;
        }
        // A device that comes back keeps its sequence history: replays stay refused.
        Device& d = it->second;
        d.kind = h->kind;
        d.rating_kw = h->rating_kw;
        d.connection = c;
        d.online = true;
        replies.emplace_back(Welcome{h->device, options_.vpp, options_.packet_s, options_.step_s});
        return;
    }
    const std::uint32_t id = std::holds_alternative<Request>(m) ? std::get<Request>(m).device
                                                                : std::get<Status>(m).device;
    const std::uint64_t seq =
        std::holds_alternative<Request>(m) ? std::get<Request>(m).seq : std::get<Status>(m).seq;
    const auto it = devices_.find(id);
    if (it == devices_.end() || !it->second.online || it->second.connection != c) {
        refuse({ErrorCode::kNotRegistered,
                fmt::format("device {} has not said hello on this connection", id), id,
                static_cast<std::int64_t>(seq)},
               replies);
        return;
    }
    Device& d = it->second;
    if (!check_sequence(d, id, seq, replies)) return;
    if (const auto* q = std::get_if<Request>(&m)) {
        ++counters_.requests;
        if (q->mode == PacketMode::kDischarge && d.kind != DeviceKind::kBattery) {
            refuse({ErrorCode::kWrongMode, "only a battery can ask for a discharge packet", id,
                    static_cast<std::int64_t>(seq)},
                   replies);
            return;
        }
        const float p_kw =
            static_cast<float>(q->mode == PacketMode::kCharge ? d.rating_kw : -d.rating_kw);
        // A device already running a packet has nothing to ask for.
        const bool grant = !d.packet && coordinator_.decide_one({id, p_kw});
        if (grant) {
            ++counters_.grants;
            ++counters_.packets_active;
            d.packet = true;
            d.packet_end_s = t_s + options_.packet_s;
            replies.emplace_back(Grant{id, seq, q->mode, options_.packet_s});
        } else {
            ++counters_.denies;
            replies.emplace_back(Deny{id, seq});
        }
        return;
    }
    const auto& s = std::get<Status>(m);
    ++counters_.statuses;
    d.reported = true;
    d.mode = s.mode;
    d.p_kw = s.p_kw;
    d.e_kwh = s.e_kwh;
    d.e_cap_kwh = s.e_cap_kwh;
    d.p_base_kw = s.p_base_kw;
    if (d.packet) {
        if (s.mode == DeviceMode::kOptedOut)
            end_packet(d, &HubCounters::packets_opted_out);
        else if (s.mode == DeviceMode::kIdle)
            // Idle before its end (a tank that left its band, a lost packet on the device's
            // side) counts as cut short, like an opt-out.
            end_packet(d, t_s >= d.packet_end_s - 0.5 * options_.step_s
                              ? &HubCounters::packets_completed
                              : &HubCounters::packets_opted_out);
    }
}

void DeviceHub::connection_closed(ConnectionId c, double /*t_s*/) {
    for (auto& [id, d] : devices_) {
        if (d.connection != c || !d.online) continue;
        d.online = false;
        d.reported = false;
        end_packet(d, &HubCounters::packets_lost);
    }
}

void DeviceHub::begin_period(double t_s) {
    for (auto& [id, d] : devices_)
        if (d.packet && t_s >= d.packet_end_s) end_packet(d, &HubCounters::packets_completed);
    const HubState now = state(t_s);
    pem::DecisionInput in;
    in.step = period_++;
    in.p_measured_mw = now.p_mw;
    in.p_target_mw = now.p_base_mw + p_ref_mw_;
    p_target_mw_ = in.p_target_mw;
    coordinator_.begin_period(in);
    ++counters_.periods;
}

HubState DeviceHub::state(double t_s) const {
    HubState s;
    s.t_s = t_s;
    s.p_ref_mw = p_ref_mw_;
    s.p_target_mw = p_target_mw_;
    s.devices = static_cast<std::int64_t>(devices_.size());
    for (const auto& [id, d] : devices_) {
        if (!d.online) continue;
        ++s.devices_online;
        if (!d.reported) continue;
        ++s.reporting;
        s.p_mw += d.p_kw * 1e-3;
        s.p_base_mw += d.p_base_kw * 1e-3;
        s.e_mwh += d.e_kwh * 1e-3;
        s.e_capacity_mwh += d.e_cap_kwh * 1e-3;
        s.charging += d.mode == DeviceMode::kCharging;
        s.discharging += d.mode == DeviceMode::kDischarging;
        s.opted_out += d.mode == DeviceMode::kOptedOut;
    }
    return s;
}

}  // namespace packetgrid::net
