// SPDX-License-Identifier: MIT
#include "packetgrid/net/device_hub.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <unordered_map>
#include <unordered_set>
#include <variant>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"
#include "packetgrid/net/detail/hub_registry.hpp"
#include "packetgrid/pem/fleet.hpp"
#include "packetgrid/pem/fleet_vpp.hpp"

namespace packetgrid::net {

bool DeviceHubOptions::is_valid(core::Refusal* why) const {
    PG_CHECK_OPTION(why, vpp, !vpp.empty() && vpp.size() <= 64);
    PG_CHECK_OPTION(why, step_s, step_s > 0.0 && step_s <= 3600.0);
    PG_CHECK_OPTION(why, packet_s, packet_s >= step_s && packet_s <= 86400.0);
    PG_CHECK_OPTION(why, max_devices, max_devices > 0);
    PG_CHECK_OPTION(why, max_messages_per_device_s, max_messages_per_device_s > 0.0);
    PG_CHECK_OPTION(why, report_deadline_s, report_deadline_s > 0.0 && report_deadline_s <= 3600.0);
    PG_CHECK_OPTION(why, offer_mw, offer_mw >= 0.0 && offer_mw < 1e6);
    return coordinator.is_valid(why);
}

namespace {

using detail::Device;
using detail::Period;
using detail::Registry;

// Online: the server's clock starts each period; a request is decided as it is read,
// against the coordinator's running estimate of the period.
class OnlinePolicy {
  public:
    void request(Registry& reg,
                 Device& d,
                 std::uint64_t seq,
                 PacketMode mode,
                 double t_s,
                 std::vector<ServerMessage>& replies) {
        ++period_.requests;
        ++reg.counters.requests_decided;
        const float p_kw =
            static_cast<float>(mode == PacketMode::kCharge ? d.rating_kw : -d.rating_kw);
        // A device already running a packet has nothing to ask for.
        if (!d.packet && reg.coordinator.decide_one({d.id, p_kw})) {
            replies.emplace_back(reg.grant(d, seq, mode, t_s));
            ++period_.grants;
        } else {
            ++reg.counters.denies;
            replies.emplace_back(Deny{d.id, seq});
        }
    }
    void status(Device& d, const Status& s) {
        d.reported = true;
        d.status = s;
    }
    // Each period publishes the sum of every online device's latest report. A device
    // silent for longer than the deadline is counted missing (its last report stands in);
    // one that never reported holds the state back until the deadline, then stands in with
    // its ledger entry: before it, a partial sum would look like a fleet that lost its load.
    void begin_period(Registry& reg, double t_s) {
        const std::int64_t period = static_cast<std::int64_t>(index_);
        std::int64_t missing = 0, never = 0;
        const pem::FleetStepStats stats = reg.aggregate(
            [&](const Device& d) {
                never += !d.reported;
                return d.reported && t_s - d.last_report_s <= deadline_;
            },
            &missing);
        const bool due = reg.online > 0 && (never == 0 || t_s - last_published_s_ >= deadline_);
        if (due) {
            if (reg.has_before) reg.publish(period, period_, stats, missing);
            reg.before = stats;
            reg.has_before = true;
            last_published_s_ = t_s;
        }
        const pem::DecisionInput in =
            pem::period_input(reg.options.step_offset + index_++, stats, p_ref_mw_);
        period_ = Period{p_ref_mw_, in.p_target_mw, 0, 0};
        reg.coordinator.begin_period(in);
        ++reg.counters.periods;
    }
    void set_deadline(double s) { deadline_ = s; }
    void set_reference(double p_ref_mw) { p_ref_mw_ = p_ref_mw; }
    double reference_mw() const { return p_ref_mw_; }
    double target_mw() const { return period_.p_target_mw; }

  private:
    double p_ref_mw_ = 0.0;    // as last set: the next period follows it
    Period period_;            // the period in progress
    std::uint64_t index_ = 0;  // periods begun
    double deadline_ = 10.0, last_published_s_ = 0.0;
};

// Lockstep: requests wait for the grid's reference of their step and are decided together;
// a step's state is published once every online device has reported it, or at its deadline.
class LockstepPolicy {
  public:
    void request(std::uint32_t slot, std::uint64_t seq, PacketMode mode, double t_s) {
        pending_.push_back({slot, seq, mode, t_s});
    }
    // Stores a report; `counts` says whether it completes a device's report of the step
    // being collected.
    void status(Device& d, const Status& s, bool* counts) {
        *counts = s.step == collecting_ && (!d.reported || d.status.step != collecting_);
        if (d.reported && d.status.step == collecting_ && s.step == collecting_ + 1) {
            // A report of the next step before this one is complete (the devices' first two
            // come together): it waits its turn.
            d.ahead = s;
            d.has_ahead = true;
        } else {
            d.reported = true;
            d.status = s;
        }
    }
    void counted(Registry& reg) {
        ++reported_;
        complete_steps(reg, false);
    }
    void device_offline(const Device& d) {
        if (d.reported && d.status.step == collecting_) --reported_;
    }
    void connections_closed(Registry& reg) {
        // The pending requests of devices gone offline go with them.
        std::erase_if(pending_, [&](const Pending& p) { return !reg.devices[p.slot].online; });
        complete_steps(reg, false);
    }
    void tick(Registry& reg, double t_s) {
        if (reg.online > 0 && reported_ < reg.online && t_s - collecting_since_s_ >= deadline_) {
            complete_steps(reg, true);
            collecting_since_s_ = t_s;
        }
    }
    bool reference(
        Registry& reg, std::int64_t step, double p_ref_mw, double t_s, AddressedReplies& replies);
    void flush(Registry& reg, double t_s, AddressedReplies& replies) {
        if (!waiting_ || waiting_->first != collecting_ - 1) return;
        const auto [step, p_ref] = *waiting_;
        waiting_.reset();
        reference(reg, step, p_ref, t_s, replies);
    }
    void set_deadline(double s) { deadline_ = s; }
    double reference_mw() const { return period_.p_ref_mw; }
    double target_mw() const { return period_.p_target_mw; }
    const std::vector<double>& latency_ms() const { return latency_ms_; }

  private:
    struct Pending {
        std::uint32_t slot;
        std::uint64_t seq;
        PacketMode mode;
        double t_s;
    };
    void complete_steps(Registry& reg, bool deadline);
    void note_latency(double ms);

    Period period_;                // the step decided last
    std::int64_t collecting_ = 0;  // the step whose reports are awaited
    std::int64_t reported_ = 0;    // online devices that reported it
    std::int64_t decided_ = -1;    // the last step decided
    double deadline_ = 10.0, collecting_since_s_ = 0.0;
    std::optional<std::pair<std::int64_t, double>> waiting_;  // a reference early for its step
    std::vector<Pending> pending_;
    std::vector<pem::PacketRequest> batch_;
    std::vector<std::uint8_t> granted_;
    std::vector<double> latency_ms_;
    std::uint64_t latency_seen_ = 0;
};

// Closes the step being collected once every online device reported it, or (`deadline`)
// with those missing standing in; then any step the devices already reported after it.
void LockstepPolicy::complete_steps(Registry& reg, bool deadline) {
    while (reg.online > 0 && (reported_ == reg.online || deadline)) {
        deadline = false;
        std::int64_t missing = 0;
        const std::int64_t step = collecting_;
        const pem::FleetStepStats stats = reg.aggregate(
            [&](const Device& d) { return d.reported && d.status.step == step; }, &missing);
        if (reg.has_before) reg.publish(collecting_, period_, stats, missing);
        reg.before = stats;
        reg.has_before = true;
        ++collecting_;
        reported_ = 0;
        for (auto& d : reg.devices) {
            if (d.has_ahead) {
                d.status = d.ahead;
                d.has_ahead = false;
            }
            reported_ += d.online && d.reported && d.status.step == collecting_;
        }
    }
}

void LockstepPolicy::note_latency(double ms) {
    // A bounded sample: the first 100k, then every k-th so the sample spans the run.
    constexpr std::size_t kMax = 100000;
    const std::uint64_t n = ++latency_seen_;
    if (latency_ms_.size() < kMax)
        latency_ms_.push_back(ms);
    else if (n % (n / kMax + 1) == 0)
        latency_ms_[n % kMax] = ms;
}

bool LockstepPolicy::reference(
    Registry& reg, std::int64_t step, double p_ref_mw, double t_s, AddressedReplies& replies) {
    if (step <= decided_) return false;
    if (step == collecting_) {  // its reports are still coming
        waiting_ = std::pair(step, p_ref_mw);
        return true;
    }
    if (step != collecting_ - 1) return false;
    // The step's requests in (device, sequence) order, decided together as in-process.
    std::sort(pending_.begin(), pending_.end(), [&](const Pending& a, const Pending& b) {
        return std::pair(reg.devices[a.slot].id, a.seq) < std::pair(reg.devices[b.slot].id, b.seq);
    });
    batch_.clear();
    for (const auto& p : pending_) {
        const Device& d = reg.devices[p.slot];
        batch_.push_back(
            {d.id, static_cast<float>(p.mode == PacketMode::kCharge ? d.rating_kw : -d.rating_kw)});
    }
    granted_.assign(batch_.size(), 0);
    const pem::DecisionInput in = pem::period_input(
        reg.options.step_offset + static_cast<std::uint64_t>(step), reg.before, p_ref_mw);
    const pem::DecisionResult r = reg.coordinator.decide(in, batch_, granted_);
    period_ = Period{p_ref_mw, in.p_target_mw, r.requests, 0};
    reg.counters.requests_decided += r.requests;
    for (std::size_t i = 0; i < pending_.size(); ++i) {
        Device& d = reg.devices[pending_[i].slot];
        ServerMessage reply;
        if (granted_[i] != 0) {
            reply = reg.grant(d, pending_[i].seq, pending_[i].mode, t_s);
            ++period_.grants;
        } else {
            ++reg.counters.denies;
            reply = Deny{d.id, pending_[i].seq};
        }
        note_latency(1e3 * (t_s - pending_[i].t_s));
        replies.emplace_back(d.connection, reply);
    }
    pending_.clear();
    std::vector<ConnectionId> connections;
    for (const auto& d : reg.devices)
        if (d.online) connections.push_back(d.connection);
    std::sort(connections.begin(), connections.end());
    connections.erase(std::unique(connections.begin(), connections.end()), connections.end());
    for (const ConnectionId c : connections) replies.emplace_back(c, StepGo{step + 1});
    decided_ = step;
    collecting_since_s_ = t_s;  // the devices run the next step from now
    ++reg.counters.periods;
    return true;
}

}  // namespace

struct DeviceHub::Impl {
    Registry reg;
    std::variant<OnlinePolicy, LockstepPolicy> policy;

    explicit Impl(const DeviceHubOptions& o) : reg(o) {
        if (o.lockstep) policy.emplace<LockstepPolicy>();
        std::visit([&](auto& p) { p.set_deadline(o.report_deadline_s); }, policy);
    }
    LockstepPolicy* lockstep() { return std::get_if<LockstepPolicy>(&policy); }
    OnlinePolicy* online() { return std::get_if<OnlinePolicy>(&policy); }

    bool check_sequence(Device& d, std::uint64_t seq, std::vector<ServerMessage>& replies);
    bool check_credential(const Hello& h, std::vector<ServerMessage>& replies);
    bool check_registration(const Device& d, const Hello& h, std::vector<ServerMessage>& replies);
    void hello(ConnectionId c, const Hello& h, std::vector<ServerMessage>& replies);
    void status(Device& d, const Status& s, double t_s, std::vector<ServerMessage>& replies);
    Device* known_device(ConnectionId c,
                         std::uint32_t id,
                         std::uint64_t seq,
                         double t_s,
                         std::vector<ServerMessage>& replies);
};

bool DeviceHub::Impl::check_sequence(Device& d,
                                     std::uint64_t seq,
                                     std::vector<ServerMessage>& replies) {
    if (d.has_seq && seq <= d.last_seq) {
        reg.refuse({ErrorCode::kReplayedSequence,
                    fmt::format("sequence {} is not above the device's last, {}", seq, d.last_seq),
                    d.id, static_cast<std::int64_t>(seq)},
                   replies);
        return false;
    }
    d.last_seq = seq;
    d.has_seq = true;
    reg.seq_dirty.insert(reg.slot_of[d.id]);
    return true;
}

bool DeviceHub::Impl::check_credential(const Hello& h, std::vector<ServerMessage>& replies) {
    using Check = Credentials::DeviceCheck;
    const Check c = reg.credentials
                        ? reg.credentials->check_device(reg.options.vpp, h.device, h.token)
                        : Check::kUnknown;
    if (c == Check::kOk) return true;
    // The same reply whether the device is unknown or its token wrong: nothing to probe.
    const bool revoked = c == Check::kRevoked;
    reg.refuse({revoked ? ErrorCode::kRevoked : ErrorCode::kUnauthorized,
                revoked ? "the device's credential is revoked"
                        : "hello without the device's own credential",
                h.device},
               replies);
    return false;
}

bool DeviceHub::Impl::check_registration(const Device& d,
                                         const Hello& h,
                                         std::vector<ServerMessage>& replies) {
    // A device's kind, rating and capacity are fixed by its first hello: its reports are
    // checked against them.
    if (!d.registered || (d.kind == h.kind && d.rating_kw == h.rating_kw &&
                          (h.e_cap_j == 0.0 || d.e_cap_j == h.e_cap_j)))
        return true;
    reg.refuse({ErrorCode::kBadMessage,
                fmt::format("device {} registered as {} of {} kW; a hello may not change that",
                            h.device, to_string(d.kind), d.rating_kw),
                h.device},
               replies);
    return false;
}

void DeviceHub::Impl::hello(ConnectionId c, const Hello& h, std::vector<ServerMessage>& replies) {
    ++reg.counters.hellos;
    if (!check_credential(h, replies)) return;
    auto it = reg.slot_of.find(h.device);
    if (it != reg.slot_of.end() && reg.devices[it->second].online &&
        reg.devices[it->second].connection != c) {
        reg.refuse({ErrorCode::kDuplicateDevice,
                    fmt::format("device {} is live on another connection", h.device), h.device},
                   replies);
        return;
    }
    if (it == reg.slot_of.end()) {
        if (reg.devices.size() >= reg.options.max_devices) {
            reg.refuse({ErrorCode::kTooLarge,
                        fmt::format("the VPP takes at most {} devices", reg.options.max_devices),
                        h.device},
                       replies);
            return;
        }
        it = reg.slot_of.emplace(h.device, static_cast<std::uint32_t>(reg.devices.size())).first;
        reg.devices.emplace_back();
        reg.devices.back().id = h.device;
    }
    // A device that comes back keeps its sequence history: replays stay refused.
    Device& d = reg.devices[it->second];
    if (!check_registration(d, h, replies)) return;
    if (!d.registered) {
        d.registered = true;
        d.kind = h.kind;
        d.rating_kw = h.rating_kw;
        d.e_cap_j = h.e_cap_j;
        reg.dirty.insert(it->second);
    }
    if (!d.online) ++reg.online;
    d.connection = c;
    d.online = true;
    replies.emplace_back(
        Welcome{h.device, reg.options.vpp, reg.options.packet_s, reg.options.step_s});
}

void DeviceHub::Impl::status(Device& d,
                             const Status& s,
                             double t_s,
                             std::vector<ServerMessage>& replies) {
    std::string why;
    if (!detail::plausible(d, s, reg.options.step_s, &why)) {
        reg.refuse({ErrorCode::kImplausible, why, d.id, static_cast<std::int64_t>(s.seq)}, replies);
        return;
    }
    ++reg.counters.statuses;
    d.last_report_s = t_s;
    bool counts = false;
    if (auto* l = lockstep())
        l->status(d, s, &counts);
    else
        online()->status(d, s);
    reg.settle_packet(d, s, t_s);
    if (counts) lockstep()->counted(reg);
}

// The device `id` live on connection `c`, after the credential, rate and sequence checks;
// null (with the refusal in `replies`) otherwise.
Device* DeviceHub::Impl::known_device(ConnectionId c,
                                      std::uint32_t id,
                                      std::uint64_t seq,
                                      double t_s,
                                      std::vector<ServerMessage>& replies) {
    const auto it = reg.slot_of.find(id);
    if (it == reg.slot_of.end() || !reg.devices[it->second].online ||
        reg.devices[it->second].connection != c) {
        reg.refuse({ErrorCode::kNotRegistered,
                    fmt::format("device {} has not said hello on this connection", id), id,
                    static_cast<std::int64_t>(seq)},
                   replies);
        return nullptr;
    }
    Device& d = reg.devices[it->second];
    if (reg.credentials && reg.credentials->device_revoked(reg.options.vpp, id)) {
        reg.refuse({ErrorCode::kRevoked, "the device's credential is revoked", id,
                    static_cast<std::int64_t>(seq)},
                   replies);
        return nullptr;
    }
    if (!reg.admit(d, t_s)) {
        reg.refuse({ErrorCode::kRateLimited,
                    fmt::format("more than {} messages per second from device {}",
                                reg.options.max_messages_per_device_s, id),
                    id, static_cast<std::int64_t>(seq)},
                   replies);
        return nullptr;
    }
    return check_sequence(d, seq, replies) ? &d : nullptr;
}

DeviceHub::DeviceHub(const DeviceHubOptions& options) : impl_(std::make_unique<Impl>(options)) {
    begin_period(0.0);
}

DeviceHub::~DeviceHub() = default;
DeviceHub::DeviceHub(DeviceHub&&) noexcept = default;
DeviceHub& DeviceHub::operator=(DeviceHub&&) noexcept = default;

void DeviceHub::refuse(const ProtocolError& e, std::vector<ServerMessage>& replies) {
    impl_->reg.refuse(e, replies);
}

void DeviceHub::handle(ConnectionId c,
                       const DeviceMessage& m,
                       double t_s,
                       std::vector<ServerMessage>& replies) {
    Impl& im = *impl_;
    Registry& reg = im.reg;
    if (std::holds_alternative<Heartbeat>(m)) {
        replies.emplace_back(HeartbeatAck{t_s});
        return;
    }
    if (const auto* h = std::get_if<Hello>(&m)) return im.hello(c, *h, replies);
    const auto* q = std::get_if<Request>(&m);
    const std::uint32_t id = q ? q->device : std::get<Status>(m).device;
    const std::uint64_t seq = q ? q->seq : std::get<Status>(m).seq;
    Device* d = im.known_device(c, id, seq, t_s, replies);
    if (d == nullptr) return;
    if (q == nullptr) return im.status(*d, std::get<Status>(m), t_s, replies);
    ++reg.counters.requests;
    if (q->mode == PacketMode::kDischarge && d->kind != DeviceKind::kBattery) {
        reg.refuse({ErrorCode::kWrongMode, "only a battery can ask for a discharge packet", id,
                    static_cast<std::int64_t>(seq)},
                   replies);
        return;
    }
    if (auto* l = im.lockstep())
        l->request(reg.slot_of[id], seq, q->mode, t_s);  // decided with the rest of its step
    else
        im.online()->request(reg, *d, seq, q->mode, t_s, replies);
}

void DeviceHub::connection_closed(ConnectionId c, double /*t_s*/) {
    Impl& im = *impl_;
    Registry& reg = im.reg;
    for (auto& d : reg.devices) {
        if (d.connection != c || !d.online) continue;
        d.online = false;
        --reg.online;
        if (auto* l = im.lockstep()) l->device_offline(d);
        d.reported = false;
        d.has_ahead = false;
        reg.end_packet(d, &HubCounters::packets_lost);
    }
    if (auto* l = im.lockstep()) l->connections_closed(reg);
}

void DeviceHub::begin_period(double t_s) {
    impl_->reg.expire_packets(t_s);
    if (auto* o = impl_->online()) o->begin_period(impl_->reg, t_s);
}

void DeviceHub::set_reference_mw(double p_ref_mw) {
    if (auto* o = impl_->online()) o->set_reference(p_ref_mw);
}

bool DeviceHub::lockstep_reference(std::int64_t step,
                                   double p_ref_mw,
                                   double t_s,
                                   AddressedReplies& replies) {
    auto* l = impl_->lockstep();
    return l != nullptr && l->reference(impl_->reg, step, p_ref_mw, t_s, replies);
}

void DeviceHub::flush_waiting_reference(double t_s, AddressedReplies& replies) {
    if (auto* l = impl_->lockstep()) l->flush(impl_->reg, t_s, replies);
}

void DeviceHub::tick(double t_s) {
    if (auto* l = impl_->lockstep()) l->tick(impl_->reg, t_s);
}

void DeviceHub::set_credentials(std::shared_ptr<const Credentials> credentials) {
    impl_->reg.credentials = std::move(credentials);
}

std::vector<PublishedState> DeviceHub::take_published() {
    std::vector<PublishedState> out;
    out.swap(impl_->reg.published);
    return out;
}

HubState DeviceHub::state(double t_s) const {
    const Impl& im = *impl_;
    HubState s;
    s.t_s = t_s;
    std::visit(
        [&](const auto& p) {
            s.p_ref_mw = p.reference_mw();
            s.p_target_mw = p.target_mw();
        },
        im.policy);
    s.devices = static_cast<std::int64_t>(im.reg.devices.size());
    for (const auto& d : im.reg.devices) {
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

const std::vector<double>& DeviceHub::decision_latency_ms() const {
    static const std::vector<double> kNone;
    const auto* l = std::get_if<LockstepPolicy>(&impl_->policy);
    return l ? l->latency_ms() : kNone;
}

void DeviceHub::warm_start(const pem::Coordinator& coordinator) {
    impl_->reg.coordinator = coordinator;
}

const HubCounters& DeviceHub::counters() const {
    return impl_->reg.counters;
}

const DeviceHubOptions& DeviceHub::options() const {
    return impl_->reg.options;
}

bool DeviceHub::has_ledger_changes() const {
    return !impl_->reg.dirty.empty();
}

DurableHub DeviceHub::take_changes(bool with_sequences) {
    Registry& reg = impl_->reg;
    DurableHub out;
    auto add = [&](std::uint32_t slot) {
        out.devices.push_back(static_cast<const DurableDevice&>(reg.devices[slot]));
    };
    for (const std::uint32_t slot : reg.dirty) {
        add(slot);
        if (!with_sequences) reg.seq_dirty.erase(slot);  // its row carries its mark
    }
    if (with_sequences) {
        for (const std::uint32_t slot : reg.seq_dirty)
            if (!reg.dirty.count(slot)) add(slot);
        reg.seq_dirty.clear();
    }
    reg.dirty.clear();
    out.p_ref_mw = std::visit([](const auto& p) { return p.reference_mw(); }, impl_->policy);
    out.counters = reg.counters;
    return out;
}

void DeviceHub::restore(const DurableHub& saved, double t_s) {
    Registry& reg = impl_->reg;
    reg.counters = saved.counters;
    reg.counters.packets_active = 0;
    for (const DurableDevice& s : saved.devices) {
        auto [it, fresh] =
            reg.slot_of.emplace(s.id, static_cast<std::uint32_t>(reg.devices.size()));
        if (fresh) reg.devices.emplace_back();
        Device& d = reg.devices[it->second];
        static_cast<DurableDevice&>(d) = s;
        d.registered = true;
        if (d.packet) ++reg.counters.packets_active;
    }
    // Packets that ended while the server was down complete now; the others keep running.
    reg.expire_packets(t_s);
    reg.counters.recovered_packets = reg.counters.packets_active;
    set_reference_mw(saved.p_ref_mw);
    reg.dirty.clear();
    reg.seq_dirty.clear();
}

}  // namespace packetgrid::net
