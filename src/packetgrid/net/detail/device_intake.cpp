// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/device_intake.hpp"

#include <fmt/format.h>

#include <variant>

namespace packetgrid::net::detail {

bool DeviceIntake::check_sequence(ConnectionId c, Device& d, std::uint64_t seq, Replies& out) {
    if (d.has_seq && seq <= d.last_seq) {
        reg_.refuse(c,
                    {ErrorCode::kReplayedSequence,
                     fmt::format("sequence {} is not above the device's last, {}", seq, d.last_seq),
                     d.id, static_cast<std::int64_t>(seq)},
                    out);
        return false;
    }
    d.last_seq = seq;
    d.has_seq = true;
    reg_.seq_dirty.insert(reg_.slot(d));
    return true;
}

bool DeviceIntake::check_credential(ConnectionId c, const Hello& h, Replies& out) {
    using Check = Credentials::DeviceCheck;
    const Check k = reg_.credentials
                        ? reg_.credentials->check_device(reg_.options.vpp, h.device, h.token)
                        : Check::kUnknown;
    if (k == Check::kOk) return true;
    // The same reply whether the device is unknown or its token wrong: nothing to probe.
    const bool revoked = k == Check::kRevoked;
    reg_.refuse(c,
                {revoked ? ErrorCode::kRevoked : ErrorCode::kUnauthorized,
                 revoked ? "the device's credential is revoked"
                         : "hello without the device's own credential",
                 h.device},
                out);
    return false;
}

bool DeviceIntake::check_registration(ConnectionId c,
                                      const Device& d,
                                      const Hello& h,
                                      Replies& out) {
    // Within what its enrollment says it is, whether it registered before or not.
    const auto enrolled =
        reg_.credentials ? reg_.credentials->enrollment(reg_.options.vpp, h.device) : std::nullopt;
    if (enrolled && !enrolled->admits(h)) {
        reg_.refuse(c,
                    {ErrorCode::kImplausibleRegistration,
                     fmt::format("device {} is enrolled as {} of at most {} kW and {} J; its "
                                 "hello claims more",
                                 h.device, to_string(enrolled->kind), enrolled->rating_kw,
                                 enrolled->e_cap_j),
                     h.device},
                    out);
        return false;
    }
    // A device's kind, rating and capacity are fixed by its first hello: its reports are
    // checked against them.
    if (!d.registered || (d.kind == h.kind && d.rating_kw == h.rating_kw &&
                          (h.e_cap_j == 0.0 || d.e_cap_j == h.e_cap_j)))
        return true;
    reg_.refuse(c,
                {ErrorCode::kBadMessage,
                 fmt::format("device {} registered as {} of {} kW; a hello may not change that",
                             h.device, to_string(d.kind), d.rating_kw),
                 h.device},
                out);
    return false;
}

void DeviceIntake::hello(ConnectionId c, const Hello& h, Replies& out) {
    ++reg_.counters.hellos;
    if (!check_credential(c, h, out) || !policy_.admits(reg_, c, h, out)) return;
    std::uint32_t slot = reg_.slot_of.find(h.device);
    if (slot != SlotIndex::kNone && reg_.devices[slot].online &&
        reg_.devices[slot].connection != c) {
        reg_.refuse(c,
                    {ErrorCode::kDuplicateDevice,
                     fmt::format("device {} is live on another connection", h.device), h.device},
                    out);
        return;
    }
    if (slot == SlotIndex::kNone) {
        if (reg_.devices.size() >= reg_.options.max_devices) {
            reg_.refuse(c,
                        {ErrorCode::kTooLarge,
                         fmt::format("the VPP takes at most {} devices", reg_.options.max_devices),
                         h.device},
                        out);
            return;
        }
        slot = static_cast<std::uint32_t>(reg_.devices.size());
        reg_.slot_of.insert(h.device, slot);
        reg_.devices.emplace_back();
        reg_.devices.back().id = h.device;
    }
    // A device that comes back keeps its sequence history: replays stay refused.
    Device& d = reg_.devices[slot];
    if (!check_registration(c, d, h, out)) return;
    d.revoked = false;  // its credential was just checked
    if (!d.registered) {
        d.registered = true;
        d.kind = h.kind;
        d.rating_kw = h.rating_kw;
        d.e_cap_j = h.e_cap_j;
        reg_.dirty.insert(slot);
    }
    if (!d.online) ++reg_.online;
    d.connection = c;
    d.online = true;
    out.emplace_back(
        c, Welcome{h.device, reg_.options.vpp, reg_.options.packet_s, reg_.options.step_s});
}

void DeviceIntake::status(ConnectionId c, Device& d, const Status& s, double t_s, Replies& out) {
    std::string why;
    if (!plausible(d, s, reg_.options.step_s, &why)) {
        reg_.refuse(c, {ErrorCode::kImplausible, why, d.id, static_cast<std::int64_t>(s.seq)}, out);
        return;
    }
    ++reg_.counters.statuses;
    d.last_report_s = t_s;
    policy_.status(reg_, d, s, t_s, out);
}

// The device `id` live on connection `c`, after the credential, rate and sequence checks;
// null (with the refusal in `out`) otherwise.
Device* DeviceIntake::known_device(
    ConnectionId c, std::uint32_t id, std::uint64_t seq, double t_s, Replies& out) {
    const std::uint32_t slot = reg_.slot_of.find(id);
    if (slot == SlotIndex::kNone || !reg_.devices[slot].online ||
        reg_.devices[slot].connection != c) {
        reg_.refuse(c,
                    {ErrorCode::kNotRegistered,
                     fmt::format("device {} has not said hello on this connection", id), id,
                     static_cast<std::int64_t>(seq)},
                    out);
        return nullptr;
    }
    Device& d = reg_.devices[slot];
    if (d.revoked) {
        reg_.refuse(c,
                    {ErrorCode::kRevoked, "the device's credential is revoked", id,
                     static_cast<std::int64_t>(seq)},
                    out);
        return nullptr;
    }
    if (!reg_.admit(d, t_s)) {
        reg_.refuse(c,
                    {ErrorCode::kRateLimited,
                     fmt::format("more than {} messages per second from device {}",
                                 reg_.options.max_messages_per_device_s, id),
                     id, static_cast<std::int64_t>(seq)},
                    out);
        return nullptr;
    }
    return check_sequence(c, d, seq, out) ? &d : nullptr;
}

void DeviceIntake::handle(ConnectionId c, const DeviceMessage& m, double t_s, Replies& out) {
    if (std::holds_alternative<Heartbeat>(m)) {
        out.emplace_back(c, HeartbeatAck{t_s});
        return;
    }
    if (const auto* h = std::get_if<Hello>(&m)) return hello(c, *h, out);
    const auto* q = std::get_if<Request>(&m);
    const std::uint32_t id = q ? q->device : std::get<Status>(m).device;
    const std::uint64_t seq = q ? q->seq : std::get<Status>(m).seq;
    Device* d = known_device(c, id, seq, t_s, out);
    if (d == nullptr) return;
    if (q == nullptr) return status(c, *d, std::get<Status>(m), t_s, out);
    ++reg_.counters.requests;
    if (q->mode == PacketMode::kDischarge && d->kind != DeviceKind::kBattery) {
        reg_.refuse(c,
                    {ErrorCode::kWrongMode, "only a battery can ask for a discharge packet", id,
                     static_cast<std::int64_t>(seq)},
                    out);
        return;
    }
    policy_.request(reg_, *d, seq, q->mode, t_s, out);
}

void DeviceIntake::connection_closed(ConnectionId c, double t_s, Replies& out) {
    for (auto& d : reg_.devices) {
        if (d.connection != c || !d.online) continue;
        d.online = false;
        --reg_.online;
        policy_.device_offline(d);
        d.reported = false;
        d.has_ahead = false;
        reg_.end_packet(d, &HubCounters::packets_lost);
    }
    policy_.connections_closed(reg_, t_s, out);
}

void DeviceIntake::set_credentials(std::shared_ptr<const Credentials> credentials) {
    reg_.credentials = std::move(credentials);
    // Looked up once here, not for every message.
    for (Device& d : reg_.devices)
        d.revoked = reg_.credentials && reg_.credentials->device_revoked(reg_.options.vpp, d.id);
}

DurableHub DeviceIntake::take_changes(bool with_sequences) {
    DurableHub out;
    auto add = [&](std::uint32_t slot) {
        out.devices.push_back(static_cast<const DurableDevice&>(reg_.devices[slot]));
    };
    reg_.dirty.for_each([&](std::uint32_t slot) {
        add(slot);
        if (!with_sequences) reg_.seq_dirty.erase(slot);  // its row carries its mark
    });
    if (with_sequences) {
        reg_.seq_dirty.for_each([&](std::uint32_t slot) {
            if (!reg_.dirty.count(slot)) add(slot);
        });
        reg_.seq_dirty.clear();
    }
    reg_.dirty.clear();
    out.p_ref_mw = policy_.reference_mw();
    out.counters = reg_.counters;
    return out;
}

void DeviceIntake::restore(const DurableHub& saved, double t_s) {
    reg_.counters = saved.counters;
    reg_.counters.packets_active = 0;
    for (const DurableDevice& s : saved.devices) {
        std::uint32_t slot = reg_.slot_of.find(s.id);
        if (slot == SlotIndex::kNone) {
            slot = static_cast<std::uint32_t>(reg_.devices.size());
            reg_.slot_of.insert(s.id, slot);
            reg_.devices.emplace_back();
        }
        Device& d = reg_.devices[slot];
        static_cast<DurableDevice&>(d) = s;
        d.registered = true;
        if (d.packet) ++reg_.counters.packets_active;
    }
    // Packets that ended while the server was down complete now; the others keep running.
    reg_.expire_packets(t_s);
    reg_.counters.recovered_packets = reg_.counters.packets_active;
    reg_.dirty.clear();
    reg_.seq_dirty.clear();
}

HubState DeviceIntake::state(double t_s) const {
    HubState s;
    s.t_s = t_s;
    s.p_ref_mw = policy_.reference_mw();
    s.p_target_mw = policy_.target_mw();
    s.devices = static_cast<std::int64_t>(reg_.devices.size());
    for (const auto& d : reg_.devices) {
        const double packet_mw =
            d.packet ? (d.packet_mode == PacketMode::kCharge ? 1e-3 : -1e-3) * d.rating_kw : 0.0;
        s.ledger_p_mw += packet_mw;
        if (!(d.online && d.reported)) {
            s.p_mw += packet_mw;  // no report since the server started: the ledger's entry
            s.devices_online += d.online;
            continue;
        }
        ++s.devices_online;
        ++s.reporting;
        s.p_mw += d.status.p_w * 1e-6;
        s.p_base_mw += d.status.p_base_w * 1e-6;
        s.e_mwh += d.status.e_j / 3.6e9;
        s.e_capacity_mwh += d.status.e_cap_j / 3.6e9;
        s.charging += d.status.mode == DeviceMode::kCharging;
        s.discharging += d.status.mode == DeviceMode::kDischarging;
        s.opted_out += d.status.mode == DeviceMode::kOptedOut;
    }
    return s;
}

}  // namespace packetgrid::net::detail
