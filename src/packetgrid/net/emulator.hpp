// SPDX-License-Identifier: MIT
#pragma once
// `packetgrid emulate`: a PEM fleet's devices as network clients of the VPP server.
//
// The devices are a pem::Fleet (the same physics and request process as in-process); each
// device step the emulator reports every device's status and sends its requests, then
// starts the packets the server granted. N devices travel over K connections: one per
// device, single messages (the paper's layout), or K shards carrying batch frames. A broken
// connection is reopened with exponential backoff; while it is down its devices' requests
// count as denied.

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <unordered_map>
#include <vector>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/credentials.hpp"
#include "packetgrid/net/endpoint.hpp"
#include "packetgrid/net/mqtt_client.hpp"
#include "packetgrid/pem/fleet_vpp.hpp"

namespace packetgrid::net {

struct EmulatorOptions {
    /// The server (ws:// or wss:// with its CA).
    Endpoint server;
    /// A sharded VPP's shards, in shard order (docs/scale-out.md): each device connects to
    /// the one it is enrolled in (shard_of_device) and `connections` counts per shard.
    /// Empty: every device connects to `server`.
    std::vector<Endpoint> shard_servers;
    /// How the devices reach their shard: a WebSocket each link, or MQTT through the broker
    /// (`mqtt`: its MQTT listener; `shards`: the VPP's shard count, which a device's topic
    /// names; docs/scale-out.md, "Devices over MQTT").
    enum class Transport { kWebSocket, kMqtt };
    Transport transport = Transport::kWebSocket;
    MqttOptions mqtt;
    int shards = 1;
    std::string vpp;  ///< empty: the server's first VPP
    /// Each device's own credential, by device id (`packetgrid devices add --tokens-out`);
    /// a device without one says hello with an empty token (an open-devices server only).
    std::unordered_map<std::uint32_t, std::string> tokens;
    /// Connections (per shard when sharded); 0 = one per device (single messages), else K
    /// connections of batch frames, each carrying a contiguous group of the devices.
    int connections = 1;
    /// Device steps to run; the fleet's step length sets the period.
    std::int64_t steps = 0;
    /// Pace: 1 = real time, 10 = ten times faster (core::is_valid_speed); 0 = unpaced, as
    /// fast as the replies come.
    double speed = 1.0;
    /// Lockstep (packetgrid hil --lockstep): the devices report their last two burn-in
    /// steps, then run each step only when the server says so (StepGo), after its
    /// decisions; `steps` is then the number of grid periods, and speed is ignored.
    bool lockstep = false;
    /// Checked before every step: when set, the emulator closes its connections and
    /// returns its report (SIGTERM from packetgrid hil). May be null.
    const std::atomic<bool>* stop = nullptr;
    /// Every send and receive; a connection silent this long is reopened.
    double timeout_s = 5.0;
    double backoff_initial_s = 0.05, backoff_max_s = 5.0;
    /// First sequence number; 0 = microseconds since the Unix epoch, so an emulator that is
    /// restarted continues above the sequence numbers the server saw from the last one.
    std::uint64_t first_seq = 0;
    bool is_valid(core::Refusal* why = nullptr) const;
};

struct EmulatorReport {
    /// denies: requests not granted, for any reason (a deny, an error, no reply, offline).
    std::int64_t steps = 0, requests = 0, grants = 0, denies = 0, errors = 0;
    std::int64_t reconnects = 0, requests_while_down = 0;
    std::vector<double> request_to_reply_ms;  ///< one sample per frame that carried requests
    double wall_s = 0.0;
};

/// What each device of fleet VPP `fleet` (with its `seed`) says in its hello: its kind,
/// rating and capacity, what a deployment enrolls it as (`hil` does, docs/security.md).
std::vector<DeviceEnrollment> fleet_enrollments(const pem::FleetVppOptions& fleet,
                                                std::uint64_t seed,
                                                core::ThreadPool* pool);

/// Makes the devices of fleet VPP `fleet` with its `seed` (what the in-process VPP's are),
/// burns them in (a coordinator of the VPP's rule standing in for the VPP before t = 0, as
/// in-process) and runs them against the server. `on_step` (may be empty) is called after
/// each step. Throws core::IoError if the server cannot be reached at the start or, in
/// lockstep, stops answering.
EmulatorReport run_emulator(const pem::FleetVppOptions& fleet,
                            std::uint64_t seed,
                            core::ThreadPool* pool,
                            const EmulatorOptions& options,
                            const std::function<void(const EmulatorReport&)>& on_step = {});

}  // namespace packetgrid::net
