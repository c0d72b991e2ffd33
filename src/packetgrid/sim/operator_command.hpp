// SPDX-License-Identifier: MIT
#pragma once
// What an operator may change while a run goes on (the paper's operator adjusting the
// controller live): POST /api/control on the VPP server forwards these to the grid process,
// whose engine applies them at its next grid step (docs/protocol.md).

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "packetgrid/sim/scenario.hpp"

namespace packetgrid::sim {

struct OperatorCommand {
    enum class Kind {
        kController,  ///< {"command":"controller","controller":"agc"|"mpc"}
        kAgcGain,     ///< {"command":"agc_gain","area":"int","ki_per_s":0.05}
        kMpcTuning,   ///< {"command":"mpc","horizon_steps":30,"throughput_cost_per_mw":...}
        kLoadStep,    ///< {"command":"load_step","area":"int","delta_mw":-20}
    };
    Kind kind = Kind::kLoadStep;
    Controller controller = Controller::kAgc;  ///< kController: kAgc or kMpc
    std::string area;                          ///< kAgcGain, kLoadStep
    double ki_per_s = 0.0;                     ///< kAgcGain
    double delta_mw = 0.0;                     ///< kLoadStep
    // kMpcTuning: the fields given (others unchanged).
    std::optional<int> horizon_steps;
    std::optional<double> throughput_cost_per_mw, vpp_regularization;
    std::optional<double> balance_penalty_per_mw, soc_penalty_per_mwh;
};

/// Parses one command; false with `why` naming the field if it is malformed or out of range.
bool parse_operator_command(std::string_view json, OperatorCommand* out, std::string* why);

}  // namespace packetgrid::sim
