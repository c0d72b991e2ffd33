// SPDX-License-Identifier: MIT
#pragma once
// The grid side of the VPP protocol, version 1 (docs/protocol.md): what travels at /ws/grid
// between the VPP server and the grid process (through the bridge). Low rate (one state and
// one reference per VPP period), so plain nlohmann::json; numbers print with round-trip
// precision, which the lockstep equality with in-process runs relies on.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "packetgrid/pem/virtual_battery.hpp"

namespace packetgrid::net {

/// A grid_live sample's event (one entry of its "events") at most, bytes as JSON: an engine
/// event or an operator command's outcome takes a few hundred. Each joins every
/// dashboard's event log, so a larger one would bloat the hello of every stream.
inline constexpr std::size_t kMaxLiveEventBytes = 8192;

/// The largest |reference| a VPP takes, MW: from the grid side, from the operator's API, and
/// from the durable state on load.
inline constexpr double kMaxReferenceMw = 1e5;

/// grid -> server.
struct GridMessage {
    enum class Type { kHello, kReference, kLive };
    Type type = Type::kHello;
    std::string token;  ///< hello: the grid credential (docs/security.md)
    std::string vpp;    ///< reference: the VPP it is for
    /// reference: the step whose state it answers (lockstep; the period starting there).
    std::int64_t step = -1;
    double p_ref_mw = 0.0;
    /// live: the engine's live sample (sim::RunOptions::on_live_sample), a JSON object as
    /// text, for the operator's dashboard.
    std::string sample;
};
/// server -> grid.
struct GridServerMessage {
    enum class Type { kWelcome, kVppState, kControl, kError };
    Type type = Type::kError;
    std::vector<std::string> vpps;  ///< welcome
    bool lockstep = false;          ///< welcome
    std::string vpp;                ///< vpp_state
    std::int64_t step = 0;          ///< vpp_state: the step the period ended at
    pem::VirtualBatteryReport report;
    /// vpp_state: devices whose report was missing (their last, or the ledger's, stood in).
    std::int64_t missing = 0;
    std::string text;  ///< control: the operator's command (JSON); error: why
};

bool parse_grid_message(std::string_view text, GridMessage* out, std::string* why);
std::string encode_grid_message(const GridMessage& m);
/// {"v":1,"type":"grid_live","sample":<sample_json>}: `sample_json` must be a JSON object.
std::string encode_grid_live(std::string_view sample_json);

bool parse_grid_server_message(std::string_view text, GridServerMessage* out, std::string* why);
std::string encode_grid_welcome(const std::vector<std::string>& vpps, bool lockstep);
std::string encode_vpp_state(const std::string& vpp,
                             std::int64_t step,
                             const pem::VirtualBatteryReport& report,
                             std::int64_t missing = 0);
std::string encode_grid_control(const std::string& command_json);
std::string encode_grid_error(const std::string& why);

}  // namespace packetgrid::net
