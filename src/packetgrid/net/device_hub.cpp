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
#include "packetgrid/net/detail/aggregator_policy.hpp"
#include "packetgrid/net/detail/hub_registry.hpp"
#include "packetgrid/net/detail/lockstep_policy.hpp"
#include "packetgrid/net/shard_protocol.hpp"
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
    PG_CHECK_OPTION(why, shards, shards >= 1 && shards <= 1024);
    PG_CHECK_OPTION(why, shard, shard >= 0 && shard < shards);
    const bool sharded = role != HubRole::kWhole;
    PG_CHECK_OPTION(why, lockstep, lockstep || !sharded);
    return coordinator.is_valid(why);
}

namespace {

using detail::AggregatorPolicy;
using detail::Device;
using detail::LockstepPolicy;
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

}  // namespace

struct DeviceHub::Impl {
    Registry reg;
    std::variant<OnlinePolicy, LockstepPolicy, AggregatorPolicy> policy;

    explicit Impl(const DeviceHubOptions& o) : reg(o) {
        if (o.role == HubRole::kAggregator)
            policy.emplace<AggregatorPolicy>(reg.options);
        else if (o.lockstep)
            policy.emplace<LockstepPolicy>();
        std::visit([&](auto& p) { p.set_deadline(o.report_deadline_s); }, policy);
    }
    LockstepPolicy* lockstep() { return std::get_if<LockstepPolicy>(&policy); }
    OnlinePolicy* online() { return std::get_if<OnlinePolicy>(&policy); }
    AggregatorPolicy* aggregator() { return std::get_if<AggregatorPolicy>(&policy); }

    bool check_shard(const Hello& h, std::vector<ServerMessage>& replies);
    bool shard_message(const BrokerMessage& m,
                       double t_s,
                       AddressedReplies& replies,
                       std::string* why);
    bool aggregator_message(const BrokerMessage& m, double t_s, std::string* why);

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
    reg.seq_dirty.insert(reg.slot(d));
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

// Scale-out: an aggregator serves no device, a shard only those enrolled in it.
bool DeviceHub::Impl::check_shard(const Hello& h, std::vector<ServerMessage>& replies) {
    const DeviceHubOptions& o = reg.options;
    if (o.role == HubRole::kWhole) return true;
    const int home = shard_of_device(h.device, o.shards);
    if (o.role == HubRole::kShard && home == o.shard) return true;
    reg.refuse({ErrorCode::kWrongShard,
                o.role == HubRole::kAggregator
                    ? fmt::format("this is VPP {}'s aggregator; device {} connects to shard {} "
                                  "of {}",
                                  o.vpp, h.device, home, o.shards)
                    : fmt::format("device {} is enrolled in shard {} of {}, not in this shard "
                                  "({})",
                                  h.device, home, o.shards, o.shard),
                h.device},
               replies);
    return false;
}

void DeviceHub::Impl::hello(ConnectionId c, const Hello& h, std::vector<ServerMessage>& replies) {
    ++reg.counters.hellos;
    if (!check_credential(h, replies) || !check_shard(h, replies)) return;
    std::uint32_t slot = reg.slot_of.find(h.device);
    if (slot != detail::SlotIndex::kNone && reg.devices[slot].online &&
        reg.devices[slot].connection != c) {
        reg.refuse({ErrorCode::kDuplicateDevice,
                    fmt::format("device {} is live on another connection", h.device), h.device},
                   replies);
        return;
    }
    if (slot == detail::SlotIndex::kNone) {
        if (reg.devices.size() >= reg.options.max_devices) {
            reg.refuse({ErrorCode::kTooLarge,
                        fmt::format("the VPP takes at most {} devices", reg.options.max_devices),
                        h.device},
                       replies);
            return;
        }
        slot = static_cast<std::uint32_t>(reg.devices.size());
        reg.slot_of.insert(h.device, slot);
        reg.devices.emplace_back();
        reg.devices.back().id = h.device;
    }
    // A device that comes back keeps its sequence history: replays stay refused.
    Device& d = reg.devices[slot];
    if (!check_registration(d, h, replies)) return;
    d.revoked = false;  // its credential was just checked
    if (!d.registered) {
        d.registered = true;
        d.kind = h.kind;
        d.rating_kw = h.rating_kw;
        d.e_cap_j = h.e_cap_j;
        reg.dirty.insert(slot);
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
    // In lockstep a packet's time is the devices' (its steps), not the wall clock's.
    reg.settle_packet(d, s, lockstep() ? static_cast<double>(s.step) * reg.options.step_s : t_s);
    if (counts) lockstep()->counted(reg, t_s);
}

// The device `id` live on connection `c`, after the credential, rate and sequence checks;
// null (with the refusal in `replies`) otherwise.
Device* DeviceHub::Impl::known_device(ConnectionId c,
                                      std::uint32_t id,
                                      std::uint64_t seq,
                                      double t_s,
                                      std::vector<ServerMessage>& replies) {
    const std::uint32_t slot = reg.slot_of.find(id);
    if (slot == detail::SlotIndex::kNone || !reg.devices[slot].online ||
        reg.devices[slot].connection != c) {
        reg.refuse({ErrorCode::kNotRegistered,
                    fmt::format("device {} has not said hello on this connection", id), id,
                    static_cast<std::int64_t>(seq)},
                   replies);
        return nullptr;
    }
    Device& d = reg.devices[slot];
    if (d.revoked) {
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
        l->request(reg, reg.slot(*d), seq, q->mode, t_s);  // decided with its step's
    else
        im.online()->request(reg, *d, seq, q->mode, t_s, replies);
}

void DeviceHub::connection_closed(ConnectionId c, double t_s) {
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
    if (auto* l = im.lockstep()) l->connections_closed(reg, t_s);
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
    if (auto* a = impl_->aggregator()) return a->reference(impl_->reg, step, p_ref_mw, t_s);
    auto* l = impl_->lockstep();
    return l != nullptr && impl_->reg.options.role == HubRole::kWhole &&
           l->reference(impl_->reg, step, p_ref_mw, t_s, replies);
}

void DeviceHub::flush_waiting_reference(double t_s, AddressedReplies& replies) {
    if (auto* l = impl_->lockstep()) l->flush(impl_->reg, t_s, replies);
    if (auto* a = impl_->aggregator()) a->flush(impl_->reg, t_s);
}

void DeviceHub::tick(double t_s) {
    if (auto* l = impl_->lockstep()) l->tick(impl_->reg, t_s);
    if (auto* a = impl_->aggregator()) a->tick(impl_->reg, t_s);
}

std::vector<BrokerMessage> DeviceHub::take_broker_messages() {
    std::vector<BrokerMessage> out;
    out.swap(impl_->reg.broker_out);
    return out;
}

namespace {
// Counts a shard message's outcome; true unless it was refused.
bool counted(HubCounters& k, ShardReports::Outcome o, std::string* why) {
    switch (o) {
        case ShardReports::Outcome::kAccepted:
            return true;
        case ShardReports::Outcome::kDuplicate:
            ++k.broker_duplicates;
            return true;
        case ShardReports::Outcome::kLate:
            ++k.broker_late;
            return true;
        case ShardReports::Outcome::kRefused:
            *why = "a shard index or count that is not this VPP's, or a step not asked for";
            return false;
    }
    return false;
}
}  // namespace

bool DeviceHub::Impl::shard_message(const BrokerMessage& m,
                                    double t_s,
                                    AddressedReplies& replies,
                                    std::string* why) {
    const std::string& vpp = reg.options.vpp;
    if (m.subject == query_subject(vpp)) {
        CutoffQuery q;
        return parse_cutoff_query(m.payload, &q, why) && q.vpp == vpp &&
               lockstep()->query(reg, q, t_s, why);
    }
    if (m.subject == cutoff_subject(vpp)) {
        CutoffDecision d;
        return parse_cutoff_decision(m.payload, &d, why) && d.vpp == vpp &&
               lockstep()->cutoff(reg, d, t_s, replies, why);
    }
    *why = "a subject a shard does not take";
    return false;
}

bool DeviceHub::Impl::aggregator_message(const BrokerMessage& m, double t_s, std::string* why) {
    const std::string& vpp = reg.options.vpp;
    const bool report = m.subject.ends_with(".report"), entries = m.subject.ends_with(".entries");
    if (report) {
        ShardReport r;
        if (!parse_shard_report(m.payload, &r, why)) return false;
        if (r.vpp != vpp || m.subject != shard_report_subject(vpp, r.shard))
            return *why = "a report on another VPP's or shard's subject", false;
        return counted(reg.counters, aggregator()->report(reg, r, t_s), why);
    }
    if (entries) {
        BucketEntries e;
        if (!parse_bucket_entries(m.payload, &e, why)) return false;
        if (e.vpp != vpp || m.subject != shard_entries_subject(vpp, e.shard))
            return *why = "entries on another VPP's or shard's subject", false;
        return counted(reg.counters, aggregator()->entries(reg, e, t_s), why);
    }
    *why = "a subject the aggregator does not take";
    return false;
}

bool DeviceHub::handle_broker_message(const BrokerMessage& m,
                                      double t_s,
                                      AddressedReplies& replies,
                                      std::string* why) {
    Impl& im = *impl_;
    ++im.reg.counters.broker_messages;
    const HubRole role = im.reg.options.role;
    bool ok = false;
    if (role == HubRole::kShard)
        ok = im.shard_message(m, t_s, replies, why);
    else if (role == HubRole::kAggregator)
        ok = im.aggregator_message(m, t_s, why);
    else
        *why = "this hub is not part of a sharded VPP";
    if (!ok) ++im.reg.counters.broker_refused;
    return ok;
}

void DeviceHub::set_credentials(std::shared_ptr<const Credentials> credentials) {
    Registry& reg = impl_->reg;
    reg.credentials = std::move(credentials);
    // Looked up once here, not for every message.
    for (Device& d : reg.devices)
        d.revoked = reg.credentials && reg.credentials->device_revoked(reg.options.vpp, d.id);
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
    if (const auto* a = std::get_if<AggregatorPolicy>(&im.policy)) {
        a->fill(im.reg, &s);
        return s;
    }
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

const std::vector<double>& DeviceHub::step_completion_ms() const {
    static const std::vector<double> kNone;
    const auto* a = std::get_if<AggregatorPolicy>(&impl_->policy);
    return a ? a->step_completion_ms() : kNone;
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
    reg.dirty.for_each([&](std::uint32_t slot) {
        add(slot);
        if (!with_sequences) reg.seq_dirty.erase(slot);  // its row carries its mark
    });
    if (with_sequences) {
        reg.seq_dirty.for_each([&](std::uint32_t slot) {
            if (!reg.dirty.count(slot)) add(slot);
        });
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
        std::uint32_t slot = reg.slot_of.find(s.id);
        if (slot == detail::SlotIndex::kNone) {
            slot = static_cast<std::uint32_t>(reg.devices.size());
            reg.slot_of.insert(s.id, slot);
            reg.devices.emplace_back();
        }
        Device& d = reg.devices[slot];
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
