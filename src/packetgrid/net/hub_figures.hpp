// SPDX-License-Identifier: MIT
#pragma once
// What a hub shows of its VPP: the operator's view (HubState), its counters, and the states
// it publishes for the grid side.

#include <cstdint>

#include "packetgrid/net/protocol.hpp"
#include "packetgrid/pem/virtual_battery.hpp"

namespace packetgrid::net {

/// The operator's view of the VPP, from the devices' status reports (an aggregator's from
/// the shards' sums of the step it closed last).
struct HubState {
    double t_s = 0.0;
    /// Sum of the reported powers; a device with no report since the server started counts
    /// as its ledger entry (a running packet's power, else 0).
    double p_mw = 0.0;
    double ledger_p_mw = 0.0;  ///< sum of the powers of the packets the ledger has running
    double p_base_mw = 0.0;    ///< sum of the reported baseline forecasts
    double p_ref_mw = 0.0;     ///< the reference being followed
    double p_target_mw = 0.0;  ///< what the coordinator aims the fleet's power at
    double e_mwh = 0.0, e_capacity_mwh = 0.0;
    std::int64_t devices = 0, devices_online = 0, reporting = 0;
    std::int64_t charging = 0, discharging = 0, opted_out = 0;

    /// Its fields by name, with unit and a label (the operator API's JSON, the dashboard's
    /// table through its field description), in the order /api/state shows them.
    template <class F>
    static void fields(F&& f) {
        f("p_mw", &HubState::p_mw, "MW", "power");
        f("ledger_p_mw", &HubState::ledger_p_mw, "MW", "power of the packets running");
        f("p_base_mw", &HubState::p_base_mw, "MW", "baseline");
        f("p_ref_mw", &HubState::p_ref_mw, "MW", "reference");
        f("p_target_mw", &HubState::p_target_mw, "MW", "target");
        f("e_mwh", &HubState::e_mwh, "MWh", "energy");
        f("e_capacity_mwh", &HubState::e_capacity_mwh, "MWh", "energy capacity");
        f("devices", &HubState::devices, "", "devices");
        f("devices_online", &HubState::devices_online, "", "online");
        f("reporting", &HubState::reporting, "", "reporting");
        f("charging", &HubState::charging, "", "charging");
        f("discharging", &HubState::discharging, "", "discharging");
        f("opted_out", &HubState::opted_out, "", "opted out");
    }
};

/// Counters for the operator and the tests; a granted packet always ends up in exactly one
/// of active, completed, opted_out, lost.
struct HubCounters {
    std::int64_t requests = 0, grants = 0, denies = 0, statuses = 0, hellos = 0;
    /// Requests the coordinator decided (lockstep: a step's requests wait for its
    /// reference, and those of the run's last step are never decided).
    std::int64_t requests_decided = 0;
    std::int64_t errors = 0;
    std::int64_t errors_by_code[kErrorCodeCount] = {};
    std::int64_t packets_active = 0, packets_completed = 0, packets_opted_out = 0, packets_lost = 0;
    std::int64_t periods = 0;
    std::int64_t steps_published = 0;
    /// States published before every device had reported (the deadline passed), and the
    /// device-steps that were missing from them.
    std::int64_t steps_incomplete = 0, reports_missing = 0;
    /// Packets restored running from the durable state after a restart.
    std::int64_t recovered_packets = 0;
    /// Scale-out: broker messages taken, refused (malformed, for another shard count),
    /// duplicated and late; aggregator steps closed with shards absent, and cutoff rounds
    /// (round 2 queries) run.
    std::int64_t broker_messages = 0, broker_refused = 0, broker_duplicates = 0, broker_late = 0;
    std::int64_t steps_shards_absent = 0, cutoff_queries = 0;

    /// Every counter but errors_by_code, by name with a line of documentation, in the order
    /// /api/state and the durable state show them.
    template <class F>
    static void fields(F&& f) {
        f("requests", &HubCounters::requests, "requests received");
        f("requests_decided", &HubCounters::requests_decided, "requests the coordinator decided");
        f("grants", &HubCounters::grants, "requests granted");
        f("denies", &HubCounters::denies, "requests denied");
        f("statuses", &HubCounters::statuses, "status reports taken");
        f("hellos", &HubCounters::hellos, "hellos received");
        f("periods", &HubCounters::periods, "decision periods (steps) decided");
        f("steps_published", &HubCounters::steps_published, "states published");
        f("steps_incomplete", &HubCounters::steps_incomplete, "states published at the deadline");
        f("reports_missing", &HubCounters::reports_missing, "device-steps missing from them");
        f("errors", &HubCounters::errors, "messages refused");
        f("packets_active", &HubCounters::packets_active, "packets running");
        f("packets_completed", &HubCounters::packets_completed, "packets run to their end");
        f("packets_opted_out", &HubCounters::packets_opted_out, "packets cut short");
        f("packets_lost", &HubCounters::packets_lost, "packets of devices that went offline");
        f("recovered_packets", &HubCounters::recovered_packets, "packets restored running");
        f("broker_messages", &HubCounters::broker_messages, "broker messages taken");
        f("broker_refused", &HubCounters::broker_refused, "broker messages refused");
        f("broker_duplicates", &HubCounters::broker_duplicates, "broker messages seen twice");
        f("broker_late", &HubCounters::broker_late, "broker messages for a step decided");
        f("steps_shards_absent", &HubCounters::steps_shards_absent,
          "steps closed with shards absent");
        f("cutoff_queries", &HubCounters::cutoff_queries, "cutoff rounds run");
    }
    /// Every counter but errors_by_code, by name (/api/state, the durable state).
    template <class F>
    void visit(F&& f) {
        fields([&](const char* name, std::int64_t HubCounters::*c, const char*) {
            f(name, this->*c);
        });
    }
};

/// A VPP state the grid side is to see: the report of the period that ended at `step`.
struct PublishedState {
    std::int64_t step = 0;
    pem::VirtualBatteryReport report;
    /// Online devices whose report of the period was missing (their last report or the
    /// ledger's expectation stands in for it).
    std::int64_t missing = 0;
};

}  // namespace packetgrid::net
