// SPDX-License-Identifier: MIT
#include "packetgrid/net/device_hub.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"
#include "packetgrid/pem/fleet.hpp"
#include "packetgrid/pem/fleet_vpp.hpp"

namespace packetgrid::net {

bool DeviceHubOptions::is_valid(std::string* why) const {
    PG_CHECK_OPTION(why, vpp, !vpp.empty() && vpp.size() <= 64);
    PG_CHECK_OPTION(why, step_s, step_s > 0.0 && step_s <= 3600.0);
    PG_CHECK_OPTION(why, packet_s, packet_s >= step_s && packet_s <= 86400.0);
    PG_CHECK_OPTION(why, max_devices, max_devices > 0);
    PG_CHECK_OPTION(why, offer_mw, offer_mw >= 0.0 && offer_mw < 1e6);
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

void DeviceHub::note_latency(double ms) {
    // A bounded sample: the first 100k, then every k-th so the sample spans the run.
    constexpr std::size_t kMax = 100000;
    const std::uint64_t n = ++latency_seen_;
    if (latency_ms_.size() < kMax)
        latency_ms_.push_back(ms);
    else if (n % (n / kMax + 1) == 0)
        latency_ms_[n % kMax] = ms;
}

void DeviceHub::grant(
    Device& d, std::uint64_t seq, PacketMode mode, double t_s, ServerMessage* reply) {
    ++counters_.grants;
    ++period_grants_;
    ++counters_.packets_active;
    d.packet = true;
    d.packet_end_s = t_s + options_.packet_s;
    *reply = Grant{d.id, seq, mode, options_.packet_s};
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
        auto it = slot_of_.find(h->device);
        if (it != slot_of_.end() && devices_[it->second].online &&
            devices_[it->second].connection != c) {
            refuse({ErrorCode::kDuplicateDevice,
                    fmt::format("device {} is live on another connection", h->device), h->device},
                   replies);
            return;
        }
        if (it == slot_of_.end()) {
            if (devices_.size() >= options_.max_devices) {
                refuse({ErrorCode::kTooLarge,
                        fmt::format("the VPP takes at most {} devices", options_.max_devices),
                        h->device},
                       replies);
                return;
            }
            it = slot_of_.emplace(h->device, static_cast<std::uint32_t>(devices_.size())).first;
            devices_.emplace_back();
            devices_.back().id = h->device;
        }
        // A device that comes back keeps its sequence history: replays stay refused.
        Device& d = devices_[it->second];
        order_dirty_ |= !d.online || d.kind != h->kind;
        if (!d.online) ++online_;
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
    const auto it = slot_of_.find(id);
    if (it == slot_of_.end() || !devices_[it->second].online ||
        devices_[it->second].connection != c) {
        refuse({ErrorCode::kNotRegistered,
                fmt::format("device {} has not said hello on this connection", id), id,
                static_cast<std::int64_t>(seq)},
               replies);
        return;
    }
    Device& d = devices_[it->second];
    if (!check_sequence(d, id, seq, replies)) return;
    if (const auto* q = std::get_if<Request>(&m)) {
        ++counters_.requests;
        if (q->mode == PacketMode::kDischarge && d.kind != DeviceKind::kBattery) {
            refuse({ErrorCode::kWrongMode, "only a battery can ask for a discharge packet", id,
                    static_cast<std::int64_t>(seq)},
                   replies);
            return;
        }
        if (options_.lockstep) {
            // Decided with the rest of its step when the grid's reference comes.
            pending_.push_back({it->second, seq, q->mode, t_s});
            return;
        }
        ++period_requests_;
        ++counters_.requests_decided;
        const float p_kw =
            static_cast<float>(q->mode == PacketMode::kCharge ? d.rating_kw : -d.rating_kw);
        // A device already running a packet has nothing to ask for.
        if (!d.packet && coordinator_.decide_one({id, p_kw})) {
            replies.emplace_back();
            grant(d, seq, q->mode, t_s, &replies.back());
        } else {
            ++counters_.denies;
            replies.emplace_back(Deny{id, seq});
        }
        return;
    }
    store_status(d, std::get<Status>(m), t_s);
}

void DeviceHub::store_status(Device& d, const Status& s, double t_s) {
    ++counters_.statuses;
    const bool counts =
        options_.lockstep && s.step == collecting_ && (!d.reported || d.status.step != collecting_);
    if (options_.lockstep && d.reported && d.status.step == collecting_ &&
        s.step == collecting_ + 1) {
        // A report of the next step before this one is complete (the devices' first two
        // come together): it waits its turn.
        d.ahead = s;
        d.has_ahead = true;
    } else {
        d.reported = true;
        d.status = s;
    }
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
    if (counts) {
        ++reported_;
        check_step_complete();
    }
}

void DeviceHub::connection_closed(ConnectionId c, double /*t_s*/) {
    for (auto& d : devices_) {
        if (d.connection != c || !d.online) continue;
        d.online = false;
        --online_;
        order_dirty_ = true;
        if (d.reported && d.status.step == collecting_ && options_.lockstep) --reported_;
        d.reported = false;
        d.has_ahead = false;
        end_packet(d, &HubCounters::packets_lost);
    }
    // Its pending requests go with it.
    std::erase_if(pending_, [&](const PendingRequest& p) { return !devices_[p.slot].online; });
    if (options_.lockstep) check_step_complete();
}

pem::FleetStepStats DeviceHub::aggregate(std::int64_t* summed) {
    if (order_dirty_) {
        order_.clear();
        for (std::uint32_t i = 0; i < devices_.size(); ++i)
            if (devices_[i].online) order_.push_back(i);
        std::sort(order_.begin(), order_.end(), [&](std::uint32_t a, std::uint32_t b) {
            const Device& x = devices_[a];
            const Device& y = devices_[b];
            return std::pair(x.kind, x.id) < std::pair(y.kind, y.id);
        });
        order_dirty_ = false;
    }
    // The fleet's order: blocks of kFleetBlockDevices per kind, in id order; device terms
    // into their block, blocks into the total (pem::Fleet::advance).
    pem::StepSums total, block;
    double e_cap_j = 0.0;
    std::int64_t in_block = 0, reported = 0;
    DeviceKind kind = DeviceKind::kWaterHeater;
    for (const std::uint32_t slot : order_) {
        const Device& d = devices_[slot];
        if (!d.reported) continue;
        if (in_block > 0 && (d.kind != kind || in_block == pem::kFleetBlockDevices)) {
            total.add(block);
            block = {};
            in_block = 0;
        }
        kind = d.kind;
        block.add(step_terms(d.status));
        ++in_block;
        ++reported;
        e_cap_j += d.status.e_cap_j;
    }
    if (in_block > 0) total.add(block);
    if (summed) *summed = reported;
    pem::FleetStepStats stats;
    pem::set_stats_from_sums(total, &stats);
    stats.e_capacity_mwh = e_cap_j / 3.6e9;
    return stats;
}

void DeviceHub::check_step_complete() {
    while (online_ > 0 && reported_ == online_) {
        const pem::FleetStepStats stats = aggregate();
        if (has_before_) {
            published_.push_back(
                {collecting_, pem::fleet_report(before_, stats, period_ref_mw_, options_.offer_mw,
                                                period_requests_, period_grants_)});
            ++counters_.steps_published;
        }
        before_ = stats;
        has_before_ = true;
        ++collecting_;
        reported_ = 0;
        for (auto& d : devices_) {
            if (d.has_ahead) {
                d.status = d.ahead;
                d.has_ahead = false;
            }
            reported_ += d.online && d.reported && d.status.step == collecting_;
        }
    }
}

bool DeviceHub::lockstep_reference(std::int64_t step,
                                   double p_ref_mw,
                                   double t_s,
                                   AddressedReplies& replies) {
    if (!options_.lockstep || step <= decided_) return false;
    if (step == collecting_) {  // its reports are still coming
        waiting_reference_ = std::pair(step, p_ref_mw);
        return true;
    }
    if (step != collecting_ - 1) return false;
    p_ref_mw_ = p_ref_mw;
    // The step's requests in (device, sequence) order, decided together as in-process.
    std::sort(
        pending_.begin(), pending_.end(), [&](const PendingRequest& a, const PendingRequest& b) {
            return std::pair(devices_[a.slot].id, a.seq) < std::pair(devices_[b.slot].id, b.seq);
        });
    batch_.clear();
    for (const auto& p : pending_) {
        const Device& d = devices_[p.slot];
        batch_.push_back(
            {d.id, static_cast<float>(p.mode == PacketMode::kCharge ? d.rating_kw : -d.rating_kw)});
    }
    granted_.assign(batch_.size(), 0);
    pem::DecisionInput in;
    in.step = options_.step_offset + static_cast<std::uint64_t>(step);
    in.p_measured_mw = before_.p_mw;
    in.p_target_mw = before_.p_base_mw + p_ref_mw;
    p_target_mw_ = in.p_target_mw;
    const pem::DecisionResult r = coordinator_.decide(in, batch_, granted_);
    period_requests_ = r.requests;
    counters_.requests_decided += r.requests;
    period_grants_ = 0;
    for (std::size_t i = 0; i < pending_.size(); ++i) {
        Device& d = devices_[pending_[i].slot];
        ServerMessage reply;
        if (granted_[i] != 0) {
            grant(d, pending_[i].seq, pending_[i].mode, t_s, &reply);
        } else {
            ++counters_.denies;
            reply = Deny{d.id, pending_[i].seq};
        }
        note_latency(1e3 * (t_s - pending_[i].t_s));
        replies.emplace_back(d.connection, reply);
    }
    pending_.clear();
    std::vector<ConnectionId> connections;
    for (const auto& d : devices_)
        if (d.online) connections.push_back(d.connection);
    std::sort(connections.begin(), connections.end());
    connections.erase(std::unique(connections.begin(), connections.end()), connections.end());
    for (const ConnectionId c : connections) replies.emplace_back(c, StepGo{step + 1});
    period_ref_mw_ = p_ref_mw;
    decided_ = step;
    ++counters_.periods;
    return true;
}

void DeviceHub::flush_waiting_reference(double t_s, AddressedReplies& replies) {
    if (!waiting_reference_ || waiting_reference_->first != collecting_ - 1) return;
    const auto [step, p_ref] = *waiting_reference_;
    waiting_reference_.reset();
    lockstep_reference(step, p_ref, t_s, replies);
}

std::vector<PublishedState> DeviceHub::take_published() {
    std::vector<PublishedState> out;
    out.swap(published_);
    return out;
}

void DeviceHub::begin_period(double t_s) {
    for (auto& d : devices_)
        if (d.packet && t_s >= d.packet_end_s) end_packet(d, &HubCounters::packets_completed);
    if (options_.lockstep) return;
    // A state is published only once every online device has reported: a partial sum (the
    // devices' first reports still on their way) would look like a fleet that lost its load.
    std::int64_t reporting = 0;
    const pem::FleetStepStats stats = aggregate(&reporting);
    const bool complete = online_ > 0 && reporting == online_;
    if (has_before_ && complete) {
        published_.push_back({static_cast<std::int64_t>(period_),
                              pem::fleet_report(before_, stats, period_ref_mw_, options_.offer_mw,
                                                period_requests_, period_grants_)});
        ++counters_.steps_published;
    }
    if (complete) {
        before_ = stats;
        has_before_ = true;
    }
    pem::DecisionInput in;
    in.step = options_.step_offset + period_++;
    in.p_measured_mw = stats.p_mw;
    in.p_target_mw = stats.p_base_mw + p_ref_mw_;
    p_target_mw_ = in.p_target_mw;
    period_ref_mw_ = p_ref_mw_;
    period_requests_ = period_grants_ = 0;
    coordinator_.begin_period(in);
    ++counters_.periods;
}

HubState DeviceHub::state(double t_s) const {
    HubState s;
    s.t_s = t_s;
    s.p_ref_mw = p_ref_mw_;
    s.p_target_mw = p_target_mw_;
    s.devices = static_cast<std::int64_t>(devices_.size());
    for (const auto& d : devices_) {
        if (!d.online) continue;
        ++s.devices_online;
        if (!d.reported) continue;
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

}  // namespace packetgrid::net
