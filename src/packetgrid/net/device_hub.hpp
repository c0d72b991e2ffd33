// SPDX-License-Identifier: MIT
#pragma once
// The VPP server's logic for one VPP, without the network: device registry, sequence checks,
// the coordinator (the same pem::Coordinator as in-process), the packet ledger and the
// aggregation of the devices' own status reports into the VPP's state. The server feeds it
// parsed messages from one thread; tests feed it directly.

#include <cstdint>
#include <optional>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "packetgrid/net/protocol.hpp"
#include "packetgrid/pem/coordinator.hpp"
#include "packetgrid/pem/virtual_battery.hpp"

namespace packetgrid::net {

using ConnectionId = std::uint64_t;

struct DeviceHubOptions {
    std::string vpp = "pem";
    /// Decision period (the devices' step), seconds.
    double step_s = 2.0;
    /// Packet length, seconds (a whole number of periods).
    double packet_s = 180.0;
    pem::CoordinatorOptions coordinator;
    std::uint64_t seed = 1;
    /// Token a hello must carry; empty: none is asked for (tests, trusted loopback).
    std::string device_token;
    /// Registered devices at most (memory bound against a hello flood).
    std::size_t max_devices = 2'000'000;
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
    bool is_valid(std::string* why) const;
};

/// The operator's view of the VPP, from the devices' status reports.
struct HubState {
    double t_s = 0.0;
    double p_mw = 0.0;         ///< sum of the reported powers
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
    std::int64_t errors_by_code[static_cast<int>(ErrorCode::kUnknownVpp) + 1] = {};
    std::int64_t packets_active = 0, packets_completed = 0, packets_opted_out = 0, packets_lost = 0;
    std::int64_t periods = 0;
    std::int64_t steps_published = 0;
};

/// A VPP state the grid side is to see: the report of the period that ended at `step`.
struct PublishedState {
    std::int64_t step = 0;
    pem::VirtualBatteryReport report;
};

/// Replies addressed to connections (lockstep decisions go to many at once).
using AddressedReplies = std::vector<std::pair<ConnectionId, ServerMessage>>;

class DeviceHub {
  public:
    /// Throws core::ConfigError for invalid options.
    explicit DeviceHub(const DeviceHubOptions& options);

    /// Handles one message from connection `c` at server time `t_s` and appends the
    /// replies for that connection. Requests are decided at once against the running
    /// estimate of the period (online mode). Never throws on the message's content.
    void handle(ConnectionId c,
                const DeviceMessage& m,
                double t_s,
                std::vector<ServerMessage>& replies);
    /// Counts a refused item (a parse error or a server-side limit) and appends its reply.
    void refuse(const ProtocolError& e, std::vector<ServerMessage>& replies);

    /// A connection closed: its devices go offline; packets they were running are lost.
    void connection_closed(ConnectionId c, double t_s);

    /// Starts a decision period at `t_s` (online mode): expired packets complete, the
    /// metered power is the sum of the latest status reports, the target is the sum of the
    /// devices' baseline forecasts plus the reference (P_target = P_base + P_ref, as
    /// in-process), and the state of the period just ended is published.
    void begin_period(double t_s);
    void set_reference_mw(double p_ref_mw) { p_ref_mw_ = p_ref_mw; }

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

    /// States ready for the grid side since the last call (oldest first).
    std::vector<PublishedState> take_published();

    HubState state(double t_s) const;
    /// Lockstep: request-to-decision times at the server, ms (the wait for the grid's
    /// reference included), a bounded sample. Online, a request is decided as it is read.
    const std::vector<double>& decision_latency_ms() const { return latency_ms_; }
    /// Starts the coordinator from another's memory (a copy taken after the in-process
    /// burn-in: the predictive rule's ledger of the last packet length's grants).
    void warm_start(const pem::Coordinator& coordinator) { coordinator_ = coordinator; }
    const HubCounters& counters() const { return counters_; }
    const DeviceHubOptions& options() const { return options_; }

  private:
    struct Device {
        std::uint32_t id = 0;
        DeviceKind kind = DeviceKind::kWaterHeater;
        double rating_kw = 0.0;
        ConnectionId connection = 0;
        bool online = false;
        std::uint64_t last_seq = 0;
        bool has_seq = false;
        // Last status report.
        bool reported = false;
        Status status;
        bool has_ahead = false;  // lockstep: a report of the step after the one collected
        Status ahead;
        // The packet the server granted, if running: ends at packet_end_s.
        bool packet = false;
        double packet_end_s = 0.0;
    };
    struct PendingRequest {
        std::uint32_t slot;
        std::uint64_t seq;
        PacketMode mode;
        double t_s;
    };
    bool check_sequence(Device& d,
                        std::uint32_t id,
                        std::uint64_t seq,
                        std::vector<ServerMessage>& replies);
    void end_packet(Device& d, std::int64_t HubCounters::*outcome);
    void store_status(Device& d, const Status& s, double t_s);
    /// The fleet's statistics from the online devices' last reports, summed in the fleet's
    /// order (by kind, water heaters first, then id; 4096-device blocks).
    /// `summed` (may be null) gets the number of devices in the sums.
    pem::FleetStepStats aggregate(std::int64_t* summed = nullptr);
    void check_step_complete();
    void grant(Device& d, std::uint64_t seq, PacketMode mode, double t_s, ServerMessage* reply);
    void note_latency(double ms);

    DeviceHubOptions options_;
    pem::Coordinator coordinator_;
    std::vector<Device> devices_;  // in registration order; never removed
    std::unordered_map<std::uint32_t, std::uint32_t> slot_of_;
    std::vector<std::uint32_t> order_;  // slots in the fleet's summation order
    bool order_dirty_ = false;
    std::int64_t online_ = 0;    // devices online
    std::int64_t reported_ = 0;  // online devices that reported the step being collected
    HubCounters counters_;
    double p_ref_mw_ = 0.0;
    double p_target_mw_ = 0.0;
    std::uint64_t period_ = 0;
    // The report under construction: the stats the last target was built on, the
    // reference and the decisions of the period.
    pem::FleetStepStats before_;
    bool has_before_ = false;
    double period_ref_mw_ = 0.0;
    std::int64_t period_requests_ = 0, period_grants_ = 0;
    std::vector<PublishedState> published_;
    // Lockstep.
    std::int64_t collecting_ = 0;  // the step whose reports are awaited
    std::int64_t decided_ = -1;    // the last step decided
    std::optional<std::pair<std::int64_t, double>> waiting_reference_;
    std::vector<PendingRequest> pending_;
    std::vector<pem::PacketRequest> batch_;
    std::vector<std::uint8_t> granted_;
    std::vector<double> latency_ms_;
    std::uint64_t latency_seen_ = 0;
};

}  // namespace packetgrid::net
