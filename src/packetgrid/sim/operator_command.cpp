// SPDX-License-Identifier: MIT
#include "packetgrid/sim/operator_command.hpp"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>

namespace packetgrid::sim {

namespace {

// A number field in [lo, hi]; absent is fine unless required.
bool number(const nlohmann::json& j,
            const char* key,
            double lo,
            double hi,
            bool required,
            std::optional<double>* out,
            std::string* why) {
    const auto it = j.find(key);
    if (it == j.end()) {
        if (required) *why = fmt::format("'{}' is missing", key);
        return !required;
    }
    if (!it->is_number() || !std::isfinite(it->get<double>()) || it->get<double>() < lo ||
        it->get<double>() > hi) {
        *why = fmt::format("'{}' must be a number in [{}, {}]", key, lo, hi);
        return false;
    }
    *out = it->get<double>();
    return true;
}

bool text(const nlohmann::json& j, const char* key, std::string* out, std::string* why) {
    const auto it = j.find(key);
    if (it == j.end() || !it->is_string() || it->get_ref<const std::string&>().empty() ||
        it->get_ref<const std::string&>().size() > 64) {
        *why = fmt::format("'{}' must be a string of 1 to 64 bytes", key);
        return false;
    }
    *out = it->get<std::string>();
    return true;
}

}  // namespace

bool parse_operator_command(std::string_view json, OperatorCommand* out, std::string* why) {
    const auto j = nlohmann::json::parse(json, nullptr, false);
    if (j.is_discarded() || !j.is_object()) {
        *why = "a command must be a JSON object";
        return false;
    }
    std::string command;
    if (!text(j, "command", &command, why)) return false;
    OperatorCommand c;
    std::optional<double> v;
    if (command == "controller") {
        c.kind = OperatorCommand::Kind::kController;
        std::string controller;
        if (!text(j, "controller", &controller, why)) return false;
        if (!core::parse_enum<Controller>(kControllerNames, controller, &c.controller) ||
            (c.controller != Controller::kAgc && c.controller != Controller::kMpc)) {
            *why = "'controller' must be \"agc\" or \"mpc\"";
            return false;
        }
    } else if (command == "agc_gain") {
        c.kind = OperatorCommand::Kind::kAgcGain;
        if (!text(j, "area", &c.area, why) || !number(j, "ki_per_s", 0.0, 1.0, true, &v, why))
            return false;
        c.ki_per_s = *v;
    } else if (command == "load_step") {
        c.kind = OperatorCommand::Kind::kLoadStep;
        if (!text(j, "area", &c.area, why) || !number(j, "delta_mw", -1e4, 1e4, true, &v, why))
            return false;
        c.delta_mw = *v;
    } else if (command == "mpc") {
        c.kind = OperatorCommand::Kind::kMpcTuning;
        std::optional<double> m;
        if (!number(j, "horizon_steps", 1, 500, false, &m, why) ||
            !number(j, "throughput_cost_per_mw", 0.0, 1e4, false, &c.throughput_cost_per_mw, why) ||
            !number(j, "vpp_regularization", 0.0, 1e4, false, &c.vpp_regularization, why) ||
            !number(j, "balance_penalty_per_mw", 1.0, 1e7, false, &c.balance_penalty_per_mw, why) ||
            !number(j, "soc_penalty_per_mwh", 1.0, 1e7, false, &c.soc_penalty_per_mwh, why))
            return false;
        if (m) {
            if (*m != std::floor(*m)) {
                *why = "'horizon_steps' must be an integer";
                return false;
            }
            c.horizon_steps = static_cast<int>(*m);
        }
    } else {
        *why =
            fmt::format("unknown command '{}' (controller, agc_gain, mpc or load_step)", command);
        return false;
    }
    *out = c;
    return true;
}

}  // namespace packetgrid::sim
