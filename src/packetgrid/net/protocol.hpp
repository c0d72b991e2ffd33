// SPDX-License-Identifier: MIT
#pragma once
// The VPP wire protocol, version 1 (docs/protocol.md): JSON text frames over WebSocket.
//
// Devices (or an emulator speaking for many) send hello, request, status and heartbeat
// messages and get welcome, grant, deny, heartbeat and error replies. A frame carries one
// message or a batch {"v":1,"type":"batch","items":[...]} of them; the reply to a batch is
// a batch. Parsing never throws: a bad frame or a bad item is an error value with a code
// and a message naming the field, which the server sends back and counts.

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "packetgrid/pem/fleet.hpp"

namespace packetgrid::net {

inline constexpr int kProtocolVersion = 1;

/// Why a frame or an item was refused; the code travels in the error reply.
enum class ErrorCode {
    kBadJson,             ///< not JSON
    kBadMessage,          ///< JSON, but a field is missing, of the wrong type or out of range
    kUnsupportedVersion,  ///< "v" is not kProtocolVersion
    kTooLarge,            ///< frame above the server's size limit, or a batch too long
    kUnauthorized,        ///< wrong or missing token
    kNotRegistered,       ///< a message for a device that did not say hello on this connection
    kDuplicateDevice,     ///< hello for a device already live on another connection
    kReplayedSequence,    ///< a sequence number not above the device's last one
    kWrongMode,           ///< a discharge request from a device that cannot discharge
    kRateLimited,         ///< the connection or device sent more than its rate allows
    kUnknownVpp,          ///< hello names a VPP the server does not run
    kRevoked,             ///< the device's credential was revoked (the connection is closed)
    kImplausible,         ///< a report outside what the device registered (kind, rating, capacity)
    kWrongShard,          ///< hello at a shard that does not serve the device (scale-out)
    kImplausibleRegistration,  ///< a hello claiming more than the device's enrollment
};
inline constexpr int kErrorCodeCount = static_cast<int>(ErrorCode::kImplausibleRegistration) + 1;
const char* to_string(ErrorCode code);

/// What a device is; only a battery may discharge. The values are stored (the server's
/// state store): append, never renumber.
enum class DeviceKind : std::uint8_t { kWaterHeater, kBattery, kHeatPump, kEvCharger };
inline constexpr int kDeviceKindCount = 4;
enum class PacketMode : std::uint8_t { kCharge, kDischarge };
/// What a device is doing, as it reports it.
enum class DeviceMode : std::uint8_t { kIdle, kCharging, kDischarging, kOptedOut };
const char* to_string(DeviceKind kind);
const char* to_string(PacketMode mode);
const char* to_string(DeviceMode mode);

// The bounds of what a device may register and number, in one place: the parser refuses a
// message beyond them, and the durable state refuses a stored value beyond them on load (a
// damaged or foreign state file must not restore what no device could have sent).
inline constexpr std::uint64_t kMaxDeviceId = 0xFFFFFFFFull;
inline constexpr std::uint64_t kMaxSequence = 1ull << 53;  // exact in a JSON double everywhere
inline constexpr double kMinRatingKw = 1e-3, kMaxRatingKw = 1e4;  ///< a hello's `rating_kw`
inline constexpr double kMaxEnergyCapJ = 1e10;                    ///< a hello's `e_cap_j`

// ---- device -> server ----

struct Hello {
    std::uint32_t device = 0;  ///< the device's id, unique within its VPP
    DeviceKind kind = DeviceKind::kWaterHeater;
    double rating_kw = 0.0;  ///< packet power
    /// Stored energy at the band ceiling, J (0: not given); a report must carry the same.
    double e_cap_j = 0.0;
    std::string vpp;    ///< empty: the server's first VPP
    std::string token;  ///< the device's own credential
};
struct Request {
    std::uint32_t device = 0;
    std::uint64_t seq = 0;  ///< strictly increasing per device, over requests and statuses
    PacketMode mode = PacketMode::kCharge;
    double z = 0.0;  ///< normalized state in [0, 1] (0 at the band floor)
};
/// A device's own report of the step it just ran: the server sums these (not its grant
/// ledger) into the VPP's power, energy and flexibility. The terms are the device's own
/// terms of the fleet's step sums (pem::StepTerms), in W and J and sent with round-trip
/// precision, so a server that rounds and adds them as the fleet does (pem::StepSums, in any
/// order) gets the in-process numbers bit for bit (docs/protocol.md).
struct Status {
    std::uint32_t device = 0;
    std::uint64_t seq = 0;
    /// The step reported, counted from t = 0 (the last burn-in step is 0); -1 when the
    /// device keeps no step count (a free-running device).
    std::int64_t step = -1;
    DeviceMode mode = DeviceMode::kIdle;
    bool on = false;   ///< drawing power at the step's end (charging or a forced opt-out)
    double z = 0.0;    ///< normalized state at the step's end
    double p_w = 0.0;  ///< mean power over the step, consumption-positive
    /// The device's forecast of its uncoordinated mean power over the next step (a tank's
    /// standby loss and expected draws); the VPP's baseline is their sum.
    double p_base_w = 0.0;
    double e_j = 0.0;      ///< stored energy above the band floor
    double e_cap_j = 0.0;  ///< stored energy at the band ceiling
    double p_max_w = 0.0;  ///< charge power it can sustain (its term of the VPP's limit)
    double p_min_w = 0.0;  ///< the same downward (negative for a battery that can discharge)
    double ramp_up_w_per_s = 0.0, ramp_down_w_per_s = 0.0;
    std::int64_t optout_events = 0, qos_violations = 0, draw_excursions = 0;
};
/// A device's terms of the step's sums (its pem::StepTerms record) into its status, and back
/// at the server: the one place that lists which travel. `mode` is the caller's; the
/// record's opt-out count follows it.
void set_step_terms(const pem::StepTerms& record, Status* status);
pem::StepTerms step_terms(const Status& status);

struct Heartbeat {};

using DeviceMessage = std::variant<Hello, Request, Status, Heartbeat>;

struct ProtocolError {
    ErrorCode code = ErrorCode::kBadMessage;
    std::string message;
    std::int64_t device = -1;  ///< the device concerned, -1 if none
    std::int64_t seq = -1;
};

/// One item of a parsed frame: a message, or why that item was refused.
using ParsedItem = std::variant<DeviceMessage, ProtocolError>;

struct ParsedFrame {
    bool batch = false;
    std::vector<ParsedItem> items;  ///< one for a single message
};

/// Parses a device frame. A frame that is not JSON, or a batch that is not an array, gives
/// one ProtocolError item; a bad item inside a batch gives an error for that item alone.
ParsedFrame parse_device_frame(std::string_view text, std::size_t max_batch_items);

// ---- server -> device ----

struct Welcome {
    std::uint32_t device = 0;
    std::string vpp;
    double packet_s = 0.0;  ///< packet length
    double step_s = 0.0;    ///< the VPP's decision period
};
struct Grant {
    std::uint32_t device = 0;
    std::uint64_t seq = 0;
    PacketMode mode = PacketMode::kCharge;
    double packet_s = 0.0;
};
struct Deny {
    std::uint32_t device = 0;
    std::uint64_t seq = 0;
};
struct HeartbeatAck {
    double server_time_s = 0.0;
};
/// Lockstep: every decision of step `step` on this connection has been sent; the devices
/// may run the step.
struct StepGo {
    std::int64_t step = 0;
};
using ServerMessage = std::variant<Welcome, Grant, Deny, HeartbeatAck, StepGo, ProtocolError>;

/// Appends one message's JSON object to `out` (no framing).
void append_json(const ServerMessage& m, std::string& out);
/// A frame of one message, or a batch frame of many.
std::string encode_frame(const std::vector<ServerMessage>& messages, bool batch);

// ---- client side: encoding device messages and decoding server replies ----

void append_json(const DeviceMessage& m, std::string& out);
std::string encode_device_frame(const std::vector<DeviceMessage>& messages, bool batch);
std::string encode_device_frame(std::span<const DeviceMessage> messages, bool batch);

/// Parses a server frame (single or batch) into `out`; false with `error` set if it is not
/// a valid server frame.
bool parse_server_frame(std::string_view text, std::vector<ServerMessage>& out, std::string* error);

}  // namespace packetgrid::net
