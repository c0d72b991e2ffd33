// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: what a hub knows of its VPP. HubCore is what every hub that
// publishes keeps (the coordinator, the counters, the reports of finished periods); a
// Registry adds the devices: each device's registration, sequence mark, rate bucket, last
// report and running packet. The policies (online, lockstep) decide on top of a Registry,
// the aggregator on a HubCore.

#include <cstdint>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "packetgrid/net/hub.hpp"
#include "packetgrid/pem/coordinator.hpp"
#include "packetgrid/pem/fleet_vpp.hpp"
#include "packetgrid/pem/step_sums.hpp"

namespace packetgrid::net::detail {

int packet_steps(const HubOptions& o);

// A device: what the durable state keeps of it (its registration, e_cap_j 0 if not given;
// its sequence mark; the packet the server granted, if running, with its direction, start
// and end), and what lives only as long as the server.
struct Device : DurableDevice {
    bool registered = false;
    ConnectionId connection = 0;
    bool online = false;
    // Per-device token bucket (rate limit); full at the device's first message.
    double tokens = -1.0, last_refill_s = 0.0;
    // Last status report.
    bool reported = false;
    double last_report_s = 0.0;  // server time of the last report
    Status status;
    bool has_ahead = false;  // lockstep: a report of the step after the one collected
    Status ahead;
    // Its credential revoked (set when the credentials change; a hello checks it anew).
    bool revoked = false;
};

// Device id -> its slot in Registry::devices, looked up for every device message: a flat
// table for ids below kDense (a fleet's ids are small and dense; the table is at most
// 16 MB), a hash map above.
class SlotIndex {
  public:
    static constexpr std::uint32_t kNone = 0xFFFFFFFFu;
    std::uint32_t find(std::uint32_t id) const {
        if (id < dense_.size()) return dense_[id];
        if (id < kDense) return kNone;
        const auto it = sparse_.find(id);
        return it == sparse_.end() ? kNone : it->second;
    }
    void insert(std::uint32_t id, std::uint32_t slot) {
        if (id >= kDense) {
            sparse_[id] = slot;
            return;
        }
        if (id >= dense_.size()) dense_.resize(std::size_t{id} + 1, kNone);
        dense_[id] = slot;
    }

  private:
    static constexpr std::uint32_t kDense = 1u << 22;
    std::vector<std::uint32_t> dense_;
    std::unordered_map<std::uint32_t, std::uint32_t> sparse_;
};

// Slots marked for the durable state, each once, in the order first marked (a mark per
// device message at most: no hashing).
class SlotSet {
  public:
    void insert(std::uint32_t slot) {
        if (slot >= marked_.size()) marked_.resize(std::size_t{slot} + 1, 0);
        if (marked_[slot] != 0) return;
        marked_[slot] = 1;
        slots_.push_back(slot);
        ++size_;
    }
    void erase(std::uint32_t slot) {
        if (!count(slot)) return;
        marked_[slot] = 0;
        --size_;
    }
    bool count(std::uint32_t slot) const { return slot < marked_.size() && marked_[slot] != 0; }
    bool empty() const { return size_ == 0; }
    // The marked slots; those erased since they were marked are left out.
    template <typename F>
    void for_each(F f) const {
        for (const std::uint32_t slot : slots_)
            if (count(slot)) f(slot);
    }
    void clear() {
        for (const std::uint32_t slot : slots_) marked_[slot] = 0;
        slots_.clear();
        size_ = 0;
    }

  private:
    std::vector<std::uint8_t> marked_;
    std::vector<std::uint32_t> slots_;
    std::size_t size_ = 0;
};

// A bounded sample of latencies, ms: the first 100k, then every k-th in place so that the
// sample spans the run.
class LatencySample {
  public:
    void add(double ms) {
        constexpr std::size_t kMax = 100000;
        const std::uint64_t n = ++seen_;
        if (values_.size() < kMax)
            values_.push_back(ms);
        else if (n % (n / kMax + 1) == 0)
            values_[n % kMax] = ms;
    }
    const std::vector<double>& values() const { return values_; }

  private:
    std::vector<double> values_;
    std::uint64_t seen_ = 0;
};

// A decision period: the reference it follows (the one its report carries), the target the
// coordinator aims at, and its decisions.
struct Period {
    double p_ref_mw = 0.0;
    double p_target_mw = 0.0;
    std::int64_t requests = 0, grants = 0;
};

// What a device stands for in a sum when its report is missing: its last report, or, if it
// never reported, its ledger entry (a running packet's power).
pem::StepTerms expected_terms(const Device& d);

// Whether a report stays inside what the device registered (D2, D11 of docs/security.md):
// powers within its rating (a water heater never discharges), ramps within a rating per
// step, its capacity the one it registered, its energy within ten capacities of the band.
bool plausible(const Device& d, const Status& s, double step_s, std::string* why);

// The integer sums of the online devices' reports, before they become statistics (a shard
// sends them as they are).
struct HubSums {
    pem::StepSums sums;
    pem::FixedEnergy e_cap;
    std::int64_t online = 0, missing = 0;
};
pem::FleetStepStats stats_of(const HubSums& s);

// What every hub that decides and publishes keeps: its options, the VPP's coordinator, the
// counters, and the reports of finished periods with the statistics the next one builds on.
struct HubCore {
    HubOptions options;
    pem::Coordinator coordinator;
    HubCounters counters;
    std::vector<PublishedState> published;
    // The statistics the period in progress was built on (its report's "before").
    pem::FleetStepStats before;
    bool has_before = false;

    explicit HubCore(const HubOptions& o);
    // Publishes the report of `period`, which ended at `step` with the statistics `after`.
    void publish(std::int64_t step,
                 const Period& period,
                 const pem::FleetStepStats& after,
                 std::int64_t missing);
};

// A hub's devices, their packets and the rest of the hub they belong to.
struct Registry : HubCore {
    std::shared_ptr<const Credentials> credentials;
    std::vector<Device> devices;  // in registration order; never removed
    SlotIndex slot_of;
    std::int64_t online = 0;
    // Slots whose registration or packet changed: written before the replies that follow.
    SlotSet dirty;
    // Slots whose sequence mark alone advanced: written with the next transaction that
    // writes everything (docs/security.md, "Durable state").
    SlotSet seq_dirty;

    explicit Registry(const HubOptions& o);

    void refuse(ConnectionId c, const ProtocolError& e, Replies& out);
    void end_packet(Device& d, std::int64_t HubCounters::*outcome);
    Grant grant(Device& d, std::uint64_t seq, PacketMode mode, double t_s);
    void expire_packets(double t_s);
    std::uint32_t slot(const Device& d) const {
        return static_cast<std::uint32_t>(&d - devices.data());
    }
    // The packet a status report ends (an opt-out, or idle before its end).
    void settle_packet(Device& d, const Status& s, double t_s);
    // The device's token bucket: false when it has sent more than its rate allows.
    bool admit(Device& d, double t_s);
    // The fleet's statistics from the online devices' reports (integer sums: in any order,
    // the in-process fleet's bits). A device for which `fresh` is false stands in with its
    // last report or the ledger's expectation and is counted in `missing`.
    template <typename Fresh>
    pem::FleetStepStats aggregate(Fresh fresh, std::int64_t* missing);
    template <typename Fresh>
    HubSums sum(Fresh fresh) const;
};

template <typename Fresh>
HubSums Registry::sum(Fresh fresh) const {
    HubSums s;
    for (const Device& d : devices) {
        if (!d.online) continue;
        const bool ok = fresh(d);
        ++s.online;
        s.missing += !ok;
        s.sums.add(ok ? step_terms(d.status) : expected_terms(d));
        s.e_cap += d.reported ? d.status.e_cap_j : d.e_cap_j;
    }
    return s;
}

template <typename Fresh>
pem::FleetStepStats Registry::aggregate(Fresh fresh, std::int64_t* missing) {
    const HubSums s = sum(fresh);
    if (missing) *missing = s.missing;
    return stats_of(s);
}

}  // namespace packetgrid::net::detail
