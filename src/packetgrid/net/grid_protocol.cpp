// SPDX-License-Identifier: MIT
#include "packetgrid/net/grid_protocol.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>

#include "packetgrid/net/protocol.hpp"

namespace packetgrid::net {

using nlohmann::json;

namespace {

// The report's fields by name, for both directions (pem::VirtualBatteryReport::fields).
template <typename Report, typename F>
void for_each_field(Report& r, F f) {
    pem::VirtualBatteryReport::fields(
        [&](const char* key, auto member, const pem::ReportFieldInfo&) { f(key, r.*member); });
}

// A field read as exactly what it is: an integer field from a JSON integer that fits, a
// number from any finite JSON number. nlohmann's own get<std::int64_t>() would convert a
// float (7e103 is undefined behaviour; grid_message_fuzz found it).
struct WrongField {
    std::string key;
};
void read_field(const json& j, const char* key, std::int64_t& out) {
    const json& v = j.at(key);
    if (!v.is_number_integer() ||
        (v.is_number_unsigned() && v.get<std::uint64_t>() > static_cast<std::uint64_t>(INT64_MAX)))
        throw WrongField{key};
    out = v.get<std::int64_t>();
}
void read_field(const json& j, const char* key, double& out) {
    const json& v = j.at(key);
    if (!v.is_number() || !std::isfinite(v.get<double>())) throw WrongField{key};
    out = v.get<double>();
}

bool versioned(const json& j, std::string* why) {
    if (!j.is_object()) {
        *why = "a message must be a JSON object";
        return false;
    }
    // Exactly the integer 1: a wider number that wraps to 1 is not the version.
    const auto v = j.find("v");
    if (v == j.end() || !v->is_number_integer() ||
        v->get<std::int64_t>() != static_cast<std::int64_t>(kProtocolVersion) ||
        (v->is_number_unsigned() && v->get<std::uint64_t>() != 1u)) {
        *why = "'v' must be 1";
        return false;
    }
    if (!j.contains("type") || !j["type"].is_string()) {
        *why = "'type' is missing";
        return false;
    }
    return true;
}

// A grid principal's 520 events of 0.9 MB once filled every dashboard's event log, and the
// log's hello went over the queued-bytes cap: each event is bounded, or the sample refused.
bool live_events_fit(const json& sample, std::string* why) {
    const auto e = sample.find("events");
    if (e == sample.end()) return true;
    if (!e->is_array()) {
        *why = "'sample.events' must be an array";
        return false;
    }
    for (std::size_t i = 0; i < e->size(); ++i) {
        const std::size_t bytes =
            (*e)[i].dump(-1, ' ', false, json::error_handler_t::replace).size();
        if (bytes > kMaxLiveEventBytes) {
            *why = fmt::format("'sample.events' item {} is {} bytes: an event is at most {}", i,
                               bytes, kMaxLiveEventBytes);
            return false;
        }
    }
    return true;
}

}  // namespace

bool parse_grid_message(std::string_view text, GridMessage* out, std::string* why) {
    const json j = json::parse(text, nullptr, false);
    if (j.is_discarded()) {
        *why = "not valid JSON";
        return false;
    }
    if (!versioned(j, why)) return false;
    const std::string type = j["type"];
    if (type == "grid_hello") {
        out->type = GridMessage::Type::kHello;
        const auto t = j.find("token");
        out->token = t != j.end() && t->is_string() ? t->get<std::string>() : "";
        return true;
    }
    if (type == "grid_live") {
        // Shown to the dashboard as it is: an object with a finite t_s is all the server
        // needs of it (the page reads each field it draws as a number or not at all).
        out->type = GridMessage::Type::kLive;
        const auto s = j.find("sample");
        if (s == j.end() || !s->is_object() || !s->contains("t_s") || !(*s)["t_s"].is_number() ||
            !std::isfinite((*s)["t_s"].get<double>())) {
            *why = "'sample' must be an object with a finite number 't_s'";
            return false;
        }
        if (!live_events_fit(*s, why)) return false;
        out->sample = s->dump(-1, ' ', false, json::error_handler_t::replace);
        return true;
    }
    if (type != "reference") {
        // Never echoed: an error carries nothing the peer sent (docs/security.md).
        *why = "unknown message type: 'type' must be grid_hello, reference or grid_live";
        return false;
    }
    out->type = GridMessage::Type::kReference;
    const auto vpp = j.find("vpp");
    const auto step = j.find("step");
    const auto p = j.find("p_ref_mw");
    if (vpp == j.end() || !vpp->is_string() || vpp->get_ref<const std::string&>().size() > 64) {
        *why = "'vpp' must be a string of at most 64 bytes";
        return false;
    }
    if (step != j.end() && (!step->is_number_integer() ||
                            (step->is_number_unsigned() ? step->get<std::uint64_t>() > (1ull << 53)
                                                        : step->get<std::int64_t>() < -1))) {
        *why = "'step' must be an integer in [-1, 2^53]";
        return false;
    }
    if (p == j.end() || !p->is_number() || !std::isfinite(p->get<double>()) ||
        std::abs(p->get<double>()) > kMaxReferenceMw) {
        *why = "'p_ref_mw' must be a number in [-1e5, 1e5]";
        return false;
    }
    out->vpp = vpp->get<std::string>();
    out->step = step != j.end() ? step->get<std::int64_t>() : -1;
    out->p_ref_mw = p->get<double>();
    return true;
}

std::string encode_grid_message(const GridMessage& m) {
    if (m.type == GridMessage::Type::kLive) return encode_grid_live(m.sample);
    json j{{"v", kProtocolVersion}};
    if (m.type == GridMessage::Type::kHello) {
        j["type"] = "grid_hello";
        if (!m.token.empty()) j["token"] = m.token;
    } else {
        j["type"] = "reference";
        j["vpp"] = m.vpp;
        if (m.step >= 0) j["step"] = m.step;
        j["p_ref_mw"] = m.p_ref_mw;
    }
    return j.dump();
}

std::string encode_grid_live(std::string_view sample_json) {
    return fmt::format("{{\"v\":{},\"type\":\"grid_live\",\"sample\":{}}}", kProtocolVersion,
                       sample_json);
}

bool parse_grid_server_message(std::string_view text, GridServerMessage* out, std::string* why) {
    const json j = json::parse(text, nullptr, false);
    if (j.is_discarded()) {
        *why = "not valid JSON";
        return false;
    }
    if (!versioned(j, why)) return false;
    const std::string type = j["type"];
    try {
        if (type == "grid_welcome") {
            out->type = GridServerMessage::Type::kWelcome;
            out->vpps = j.at("vpps").get<std::vector<std::string>>();
            out->lockstep = j.at("lockstep").get<bool>();
        } else if (type == "vpp_state") {
            out->type = GridServerMessage::Type::kVppState;
            out->vpp = j.at("vpp").get<std::string>();
            read_field(j, "step", out->step);
            out->missing = 0;
            if (j.contains("missing")) read_field(j, "missing", out->missing);
            const json& r = j.at("report");
            for_each_field(out->report,
                           [&](const char* key, auto& field) { read_field(r, key, field); });
        } else if (type == "control") {
            out->type = GridServerMessage::Type::kControl;
            out->text = j.at("command").dump();
        } else if (type == "error") {
            out->type = GridServerMessage::Type::kError;
            out->text = j.value("message", "");
        } else {
            *why = "unknown message type '" + type + "'";
            return false;
        }
    } catch (const json::exception& e) {
        *why = std::string("a field is missing or of the wrong type: ") + e.what();
        return false;
    } catch (const WrongField& e) {
        *why = "'" + e.key + "' must be a finite number (an integer for a count or a step)";
        return false;
    }
    return true;
}

std::string encode_grid_welcome(const std::vector<std::string>& vpps, bool lockstep) {
    return json{
        {"v", kProtocolVersion}, {"type", "grid_welcome"}, {"vpps", vpps}, {"lockstep", lockstep}}
        .dump();
}

std::string encode_vpp_state(const std::string& vpp,
                             std::int64_t step,
                             const pem::VirtualBatteryReport& report,
                             std::int64_t missing) {
    json r = json::object();
    for_each_field(report, [&](const char* key, const auto& field) { r[key] = field; });
    json j{{"v", kProtocolVersion},
           {"type", "vpp_state"},
           {"vpp", vpp},
           {"step", step},
           {"report", r}};
    if (missing > 0) j["missing"] = missing;
    return j.dump();
}

std::string encode_grid_control(const std::string& command_json) {
    return json{
        {"v", kProtocolVersion}, {"type", "control"}, {"command", json::parse(command_json)}}
        .dump();
}

std::string encode_grid_error(const std::string& why) {
    return json{{"v", kProtocolVersion}, {"type", "error"}, {"message", why}}.dump(
        -1, ' ', false, json::error_handler_t::replace);
}

}  // namespace packetgrid::net
