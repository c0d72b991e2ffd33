// SPDX-License-Identifier: MIT
#pragma once
// The VPP server's logic for one VPP, without the network: device registry, sequence checks,
// the coordinator (the same pem::Coordinator as in-process), the packet ledger and the
// aggregation of the devices' own status reports into the VPP's state. The server feeds it
// parsed messages from one thread; tests feed it directly.

#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "packetgrid/net/protocol.hpp"
#include "packetgrid/pem/coordinator.hpp"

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
    bool is_valid(std::string* why) const;
};

/// The VPP's state as the grid side sees it, from the devices' status reports.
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
    std::int64_t errors = 0;
    std::int64_t errors_by_code[static_cast<int>(ErrorCode::kUnknownVpp) + 1] = {};
    std::int64_t packets_active = 0, packets_completed = 0, packets_opted_out = 0, packets_lost = 0;
    std::int64_t periods = 0;
};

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

    /// Starts a decision period at `t_s`: expired packets complete, the metered power is the
    /// sum of the latest status reports, and the target is the sum of the devices' baseline
    /// forecasts plus the reference (P_target = P_base + P_ref, as in-process).
    void begin_period(double t_s);
    void set_reference_mw(double p_ref_mw) { p_ref_mw_ = p_ref_mw; }

    HubState state(double t_s) const;
    const HubCounters& counters() const { return counters_; }
    const DeviceHubOptions& options() const { return options_; }

  private:
    struct Device {
        DeviceKind kind = DeviceKind::kWaterHeater;
        double rating_kw = 0.0;
        ConnectionId connection = 0;
        bool online = false;
        std::uint64_t last_seq = 0;
        bool has_seq = false;
        // Last status report.
        bool reported = false;
        DeviceMode mode = DeviceMode::kIdle;
        double p_kw = 0.0, e_kwh = 0.0, e_cap_kwh = 0.0, p_base_kw = 0.0;
        // The packet the server granted, if running: ends at packet_end_s.
        bool packet = false;
        double packet_end_s = 0.0;
    };
    bool check_sequence(Device& d,
                        std::uint32_t id,
                        std::uint64_t seq,
                        std::vector<ServerMessage>& replies);
    void end_packet(Device& d, std::int64_t HubCounters::*outcome);

    DeviceHubOptions options_;
    pem::Coordinator coordinator_;
    std::unordered_map<std::uint32_t, Device> devices_;
    HubCounters counters_;
    double p_ref_mw_ = 0.0;
    double p_target_mw_ = 0.0;
    std::uint64_t period_ = 0;
};

}  // namespace packetgrid::net
