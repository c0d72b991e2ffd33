// SPDX-License-Identifier: MIT
#pragma once
// The VPP server's logic for one VPP, without the network: device registry, sequence checks,
// the coordinator (the same pem::Coordinator as in-process), the packet ledger and the
// aggregation of the devices' own status reports into the VPP's state. The server feeds it
// parsed messages from one thread; tests feed it directly.
//
// Two policies decide requests (DeviceHubOptions::lockstep): online, each request as it
// arrives against the running estimate of a period that the server's clock starts; and
// lockstep, a step's requests together once the grid's reference for the step comes, exactly
// as the in-process coordinator decides them.

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/credentials.hpp"
#include "packetgrid/net/nats_connection.hpp"
#include "packetgrid/net/protocol.hpp"
#include "packetgrid/pem/coordinator.hpp"
#include "packetgrid/pem/virtual_battery.hpp"

namespace packetgrid::net {

using ConnectionId = std::uint64_t;

/// A hub's place in the scale-out layout (docs/scale-out.md).
enum class HubRole : std::uint8_t {
    kWhole,       ///< every device of the VPP, and its state to the grid side
    kShard,       ///< the devices of one shard; each step's sums and requests to the broker
    kAggregator,  ///< no devices; the shards' reports combined into the VPP the grid sees
};

struct DeviceHubOptions {
    std::string vpp = "pem";
    /// Decision period (the devices' step), seconds.
    double step_s = 2.0;
    /// Packet length, seconds (a whole number of periods).
    double packet_s = 180.0;
    pem::CoordinatorOptions coordinator;
    std::uint64_t seed = 1;
    /// Who the devices are: a hello must carry the device's own credential. Null: every
    /// device is refused (the server sets the credentials it loaded).
    std::shared_ptr<const Credentials> credentials;
    /// Registered devices at most (memory bound against a hello flood).
    std::size_t max_devices = 2'000'000;
    /// Messages one device may send per second (a burst of one second's worth, at least
    /// four); beyond it its messages are refused as rate_limited.
    double max_messages_per_device_s = 100.0;
    /// How long a state waits for missing reports, seconds of server time: after it, the
    /// step (lockstep) or period (online) is published with the missing devices counted
    /// and their last report, or the ledger's expectation when they never reported, in
    /// their place (docs/protocol.md, "What the VPP's power is").
    double report_deadline_s = 10.0;
    /// The VPP's registered regulation capacity, MW: its reported limits are capped at it
    /// (0: no cap), as in-process.
    double offer_mw = 0.0;
    /// Lockstep (packetgrid hil --lockstep): requests wait for the grid's reference of their
    /// step and are decided together, exactly as the in-process coordinator decides; the
    /// devices run a step when told (StepGo) and the step's state is published once every
    /// online device has reported it. Otherwise requests are decided as they arrive.
    bool lockstep = false;
    /// Decision index of t = 0 (the burn-in's length in periods), so that the coordinator's
    /// random draws line up with the in-process coordinator's.
    std::uint64_t step_offset = 0;
    /// Scale-out (lockstep only): a shard serves the devices whose shard_of_device() is
    /// `shard` of `shards` and refuses the others (wrong_shard); an aggregator expects a
    /// report from each of the `shards` every step.
    HubRole role = HubRole::kWhole;
    int shard = 0, shards = 1;
    bool is_valid(core::Refusal* why = nullptr) const;
};

/// The operator's view of the VPP, from the devices' status reports.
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

    /// Every counter but errors_by_code, by name (/api/state, the durable state).
    template <class F>
    void visit(F&& f) {
        f("requests", requests);
        f("requests_decided", requests_decided);
        f("grants", grants);
        f("denies", denies);
        f("statuses", statuses);
        f("hellos", hellos);
        f("periods", periods);
        f("steps_published", steps_published);
        f("steps_incomplete", steps_incomplete);
        f("reports_missing", reports_missing);
        f("errors", errors);
        f("packets_active", packets_active);
        f("packets_completed", packets_completed);
        f("packets_opted_out", packets_opted_out);
        f("packets_lost", packets_lost);
        f("recovered_packets", recovered_packets);
        f("broker_messages", broker_messages);
        f("broker_refused", broker_refused);
        f("broker_duplicates", broker_duplicates);
        f("broker_late", broker_late);
        f("steps_shards_absent", steps_shards_absent);
        f("cutoff_queries", cutoff_queries);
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

/// A device as the durable state keeps it: its registration, its sequence high-water mark
/// and its packet, if one is running (times in server seconds).
struct DurableDevice {
    std::uint32_t id = 0;
    DeviceKind kind = DeviceKind::kWaterHeater;
    double rating_kw = 0.0, e_cap_j = 0.0;
    std::uint64_t last_seq = 0;
    bool has_seq = false;
    bool packet = false;
    PacketMode packet_mode = PacketMode::kCharge;
    double packet_start_s = 0.0, packet_end_s = 0.0;
};
/// What the durable state stores of a hub: the devices that changed, the reference, the
/// counters.
struct DurableHub {
    std::vector<DurableDevice> devices;
    double p_ref_mw = 0.0;
    HubCounters counters;
};

/// Replies addressed to connections (lockstep decisions go to many at once).
using AddressedReplies = std::vector<std::pair<ConnectionId, ServerMessage>>;

class DeviceHub {
  public:
    /// Throws core::ConfigError for invalid options.
    explicit DeviceHub(const DeviceHubOptions& options);
    ~DeviceHub();
    DeviceHub(DeviceHub&&) noexcept;
    DeviceHub& operator=(DeviceHub&&) noexcept;

    /// Handles one message from connection `c` at server time `t_s` and appends the
    /// replies for that connection. Never throws on the message's content.
    void handle(ConnectionId c,
                const DeviceMessage& m,
                double t_s,
                std::vector<ServerMessage>& replies);
    /// Counts a refused item (a parse error or a server-side limit) and appends its reply.
    void refuse(const ProtocolError& e, std::vector<ServerMessage>& replies);

    /// A connection closed: its devices go offline; packets they were running are lost.
    void connection_closed(ConnectionId c, double t_s);

    /// Starts a decision period at `t_s`: expired packets complete; online, the metered
    /// power is the sum of the latest status reports, the target is the sum of the
    /// devices' baseline forecasts plus the reference (P_target = P_base + P_ref, as
    /// in-process), and the state of the period just ended is published.
    void begin_period(double t_s);
    /// Online: the reference the next period follows (the one in progress keeps its own).
    void set_reference_mw(double p_ref_mw);

    /// Lockstep: the grid's reference for the period starting at `step`. Decides the
    /// requests of that step (once its state is complete), appends the grants, denies and a
    /// StepGo{step + 1} for every connection with devices; a reference for a step not yet
    /// complete waits for it. False (and nothing done) if `step` is not the next one.
    bool lockstep_reference(std::int64_t step,
                            double p_ref_mw,
                            double t_s,
                            AddressedReplies& replies);
    /// Lockstep: also decides a reference that was waiting, once its step completed.
    void flush_waiting_reference(double t_s, AddressedReplies& replies);
    /// Closes a step (lockstep) or a state (online) whose report deadline has passed.
    void tick(double t_s);

    /// The credentials devices are checked against from now on (the file changed). A
    /// revoked device is refused at its next message, with a `revoked` error that closes
    /// its connection.
    void set_credentials(std::shared_ptr<const Credentials> credentials);

    /// Whether a registration or a packet changed since the last take_changes: the server
    /// must then commit before it sends the replies that follow.
    bool has_ledger_changes() const;
    /// The devices whose registration or packet changed since the last call (and, with
    /// `with_sequences`, those whose sequence mark alone advanced), with the reference and
    /// the counters: what the state store writes in one transaction.
    DurableHub take_changes(bool with_sequences = true);
    /// Starts from a saved state at server time `t_s`: packets whose end has passed
    /// complete, the others keep running (counted in recovered_packets); the devices are
    /// offline until they say hello again.
    void restore(const DurableHub& saved, double t_s);

    /// Scale-out: the messages for the broker since the last call (a shard's reports and
    /// bucket entries, an aggregator's queries and cutoffs), in order.
    std::vector<BrokerMessage> take_broker_messages();
    /// Scale-out: a message the broker delivered for this hub's VPP. A shard answers a query
    /// and applies a cutoff (its grants, denies and StepGo in `replies`); an aggregator
    /// adds a shard's report or bucket entries. False, with `why`, for a message that does
    /// not parse or does not belong (counted; never a crash).
    bool handle_broker_message(const BrokerMessage& m,
                               double t_s,
                               AddressedReplies& replies,
                               std::string* why);

    /// States ready for the grid side since the last call (oldest first).
    std::vector<PublishedState> take_published();

    HubState state(double t_s) const;
    /// Lockstep: request-to-decision times at the server, ms (the wait for the grid's
    /// reference included), a bounded sample. Online, a request is decided as it is read.
    const std::vector<double>& decision_latency_ms() const;
    /// Aggregator: from a step's cutoff to the close of the next step (the shards' devices
    /// ran it and every shard reported it), ms, a bounded sample.
    const std::vector<double>& step_completion_ms() const;
    /// Starts the coordinator from another's memory (a copy taken after the in-process
    /// burn-in: the predictive rule's ledger of the last packet length's grants).
    void warm_start(const pem::Coordinator& coordinator);
    const HubCounters& counters() const;
    const DeviceHubOptions& options() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace packetgrid::net
