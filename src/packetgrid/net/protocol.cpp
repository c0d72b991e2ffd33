// SPDX-License-Identifier: MIT
#include "packetgrid/net/protocol.hpp"

#include <fmt/compile.h>
#include <fmt/format.h>

#include <cmath>
#include <iterator>
#include <nlohmann/json.hpp>

#include "packetgrid/net/detail/flat_json.hpp"

namespace packetgrid::net {

using nlohmann::json;

const char* to_string(ErrorCode code) {
    switch (code) {
        case ErrorCode::kBadJson:
            return "bad_json";
        case ErrorCode::kBadMessage:
            return "bad_message";
        case ErrorCode::kUnsupportedVersion:
            return "unsupported_version";
        case ErrorCode::kTooLarge:
            return "too_large";
        case ErrorCode::kUnauthorized:
            return "unauthorized";
        case ErrorCode::kNotRegistered:
            return "not_registered";
        case ErrorCode::kDuplicateDevice:
            return "duplicate_device";
        case ErrorCode::kReplayedSequence:
            return "replayed_sequence";
        case ErrorCode::kWrongMode:
            return "wrong_mode";
        case ErrorCode::kRateLimited:
            return "rate_limited";
        case ErrorCode::kUnknownVpp:
            return "unknown_vpp";
        case ErrorCode::kRevoked:
            return "revoked";
        case ErrorCode::kImplausible:
            return "implausible_report";
        case ErrorCode::kWrongShard:
            return "wrong_shard";
        case ErrorCode::kImplausibleRegistration:
            return "implausible_registration";
    }
    return "?";
}

void set_step_terms(const pem::StepTerms& r, Status* s) {
    s->on = r.devices_on != 0;
    s->p_w = r.p_w;
    s->p_base_w = r.p_base_w;
    s->e_j = r.e_j;
    s->p_max_w = r.p_max_w;
    s->p_min_w = r.p_min_w;
    s->ramp_up_w_per_s = r.ramp_up_w_per_s;
    s->ramp_down_w_per_s = r.ramp_down_w_per_s;
    s->optout_events = r.optout_events;
    s->qos_violations = r.qos_violations;
    s->draw_excursions = r.draw_excursions;
}

pem::StepTerms step_terms(const Status& s) {
    pem::StepTerms t;
    t.p_w = s.p_w;
    t.p_base_w = s.p_base_w;
    t.e_j = s.e_j;
    t.p_max_w = s.p_max_w;
    t.p_min_w = s.p_min_w;
    t.ramp_up_w_per_s = s.ramp_up_w_per_s;
    t.ramp_down_w_per_s = s.ramp_down_w_per_s;
    t.devices_on = s.on;
    t.opted_out = s.mode == DeviceMode::kOptedOut;
    t.optout_events = s.optout_events;
    t.qos_violations = s.qos_violations;
    t.draw_excursions = s.draw_excursions;
    return t;
}

const char* to_string(DeviceKind kind) {
    switch (kind) {
        case DeviceKind::kBattery:
            return "battery";
        case DeviceKind::kHeatPump:
            return "heat_pump";
        case DeviceKind::kEvCharger:
            return "ev_charger";
        case DeviceKind::kWaterHeater:
            break;
    }
    return "water_heater";
}
const char* to_string(PacketMode mode) {
    return mode == PacketMode::kDischarge ? "discharge" : "charge";
}
const char* to_string(DeviceMode mode) {
    switch (mode) {
        case DeviceMode::kIdle:
            return "idle";
        case DeviceMode::kCharging:
            return "charging";
        case DeviceMode::kDischarging:
            return "discharging";
        case DeviceMode::kOptedOut:
            return "opted_out";
    }
    return "?";
}

namespace {

// Deeper nesting than any message has is refused before the JSON parser sees it.
constexpr int kMaxDepth = 8;

bool nesting_within(std::string_view text, int max_depth) {
    int depth = 0;
    bool in_string = false, escaped = false;
    for (char c : text) {
        if (in_string) {
            if (escaped)
                escaped = false;
            else if (c == '\\')
                escaped = true;
            else if (c == '"')
                in_string = false;
        } else if (c == '"') {
            in_string = true;
        } else if (c == '[' || c == '{') {
            if (++depth > max_depth) return false;
        } else if (c == ']' || c == '}') {
            --depth;
        }
    }
    return true;
}

// Field readers over an item's fields (from either parser): each names the field it refuses.
struct Reader {
    const detail::Fields& f;
    ProtocolError* error;
    using Kind = detail::Value::Kind;

    bool fail(const std::string& why) {
        error->code = ErrorCode::kBadMessage;
        error->message = why;
        return false;
    }
    bool uint(std::string_view key, std::uint64_t max, std::uint64_t* out) {
        const detail::Value v = f.get(key);
        if (v.kind == Kind::kMissing) return fail(fmt::format("'{}' is missing", key));
        if (v.kind != Kind::kUnsigned || v.u > max)
            return fail(fmt::format("'{}' must be an integer in [0, {}]", key, max));
        *out = v.u;
        return true;
    }
    // An optional count of 0 or 1, as an integer (0.5 is no count).
    bool flag(std::string_view key, std::uint64_t* out) {
        const detail::Value v = f.get(key);
        if (v.kind == Kind::kMissing) return true;
        if (v.kind != Kind::kUnsigned || v.u > 1)
            return fail(fmt::format("'{}' must be an integer in [0, 1]", key));
        *out = v.u;
        return true;
    }
    bool number(std::string_view key, double lo, double hi, double* out, bool required = true) {
        const detail::Value v = f.get(key);
        if (v.kind == Kind::kMissing)
            return required ? fail(fmt::format("'{}' is missing", key)) : true;
        const double x = v.number();
        if (!v.is_number() || !std::isfinite(x) || x < lo || x > hi)
            return fail(fmt::format("'{}' must be a number in [{}, {}]", key, lo, hi));
        *out = x;
        return true;
    }
    bool view(std::string_view key, std::size_t max_len, std::string_view* out, bool required) {
        const detail::Value v = f.get(key);
        if (v.kind == Kind::kMissing)
            return required ? fail(fmt::format("'{}' is missing", key)) : true;
        if (v.kind != Kind::kString || v.s.size() > max_len)
            return fail(fmt::format("'{}' must be a string of at most {} bytes", key, max_len));
        *out = v.s;
        return true;
    }
    bool text(std::string_view key, std::size_t max_len, std::string* out, bool required) {
        std::string_view v;
        if (!view(key, max_len, &v, required)) return false;
        out->assign(v);
        return true;
    }
    template <typename E, std::size_t N>
    bool choice(std::string_view key, const std::pair<const char*, E> (&options)[N], E* out) {
        std::string_view s;
        if (!view(key, 32, &s, true)) return false;
        for (const auto& [name, value] : options)
            if (s == name) {
                *out = value;
                return true;
            }
        std::string names;
        for (const auto& [name, value] : options)
            names += (names.empty() ? "" : ", ") + std::string(name);
        return fail(fmt::format("'{}' must be one of {}", key, names));
    }
};

constexpr std::uint64_t kMaxDevice = kMaxDeviceId;
constexpr std::uint64_t kMaxSeq = kMaxSequence;

ParsedItem parse_item(const detail::Fields& fields, bool in_batch) {
    ProtocolError err;
    Reader r{fields, &err};
    using Kind = detail::Value::Kind;
    // The device and sequence number, when readable, go into any error about the item.
    if (const auto d = fields.get("device"); d.kind == Kind::kUnsigned && d.u <= kMaxDevice)
        err.device = static_cast<std::int64_t>(d.u);
    if (const auto q = fields.get("seq"); q.kind == Kind::kUnsigned && q.u <= kMaxSeq)
        err.seq = static_cast<std::int64_t>(q.u);
    if (!in_batch) {
        const auto v = fields.get("v");
        if ((v.kind != Kind::kUnsigned && v.kind != Kind::kInteger) ||
            v.number() != kProtocolVersion) {
            err.code = ErrorCode::kUnsupportedVersion;
            err.message = fmt::format("'v' must be {}", kProtocolVersion);
            return err;
        }
    }
    std::string_view type;
    if (!r.view("type", 32, &type, true)) return err;
    std::uint64_t device = 0, seq = 0;
    if (type == "heartbeat") return DeviceMessage{Heartbeat{}};
    if (type == "hello") {
        Hello h;
        if (!r.uint("device", kMaxDevice, &device)) return err;
        h.device = static_cast<std::uint32_t>(device);
        if (!r.choice("kind",
                      {std::pair{"water_heater", DeviceKind::kWaterHeater},
                       std::pair{"battery", DeviceKind::kBattery},
                       std::pair{"heat_pump", DeviceKind::kHeatPump},
                       std::pair{"ev_charger", DeviceKind::kEvCharger}},
                      &h.kind) ||
            !r.number("rating_kw", kMinRatingKw, kMaxRatingKw, &h.rating_kw) ||
            !r.number("e_cap_j", 0.0, kMaxEnergyCapJ, &h.e_cap_j, false) ||
            !r.text("vpp", 64, &h.vpp, false) || !r.text("token", 256, &h.token, false))
            return err;
        return DeviceMessage{h};
    }
    if (type == "request") {
        Request q;
        if (!r.uint("device", kMaxDevice, &device) || !r.uint("seq", kMaxSeq, &seq)) return err;
        q.device = static_cast<std::uint32_t>(device);
        q.seq = seq;
        if (!r.choice("mode",
                      {std::pair{"charge", PacketMode::kCharge},
                       std::pair{"discharge", PacketMode::kDischarge}},
                      &q.mode) ||
            !r.number("z", -100.0, 100.0, &q.z))
            return err;
        return DeviceMessage{q};
    }
    if (type == "status") {
        Status s;
        if (!r.uint("device", kMaxDevice, &device) || !r.uint("seq", kMaxSeq, &seq)) return err;
        s.device = static_cast<std::uint32_t>(device);
        s.seq = seq;
        double step = -1.0;
        std::uint64_t on = 0, optouts = 0, qos = 0, excursions = 0;
        // Bounds: a device of at most 10 MW and 10 GJ (a large battery), well above any kind.
        constexpr double kW = 1e7, kJ = 1e10;
        if (!r.choice(
                "mode",
                {std::pair{"idle", DeviceMode::kIdle}, std::pair{"charging", DeviceMode::kCharging},
                 std::pair{"discharging", DeviceMode::kDischarging},
                 std::pair{"opted_out", DeviceMode::kOptedOut}},
                &s.mode) ||
            !r.number("step", -1.0, 1e15, &step, false) || !r.flag("on", &on) ||
            !r.number("z", -100.0, 100.0, &s.z) || !r.number("p_w", -kW, kW, &s.p_w) ||
            !r.number("p_base_w", -kW, kW, &s.p_base_w, false) ||
            !r.number("e_j", -kJ, kJ, &s.e_j, false) ||
            !r.number("e_cap_j", 0.0, kJ, &s.e_cap_j, false) ||
            !r.number("p_max_w", -kW, kW, &s.p_max_w, false) ||
            !r.number("p_min_w", -kW, kW, &s.p_min_w, false) ||
            !r.number("ramp_up_w_per_s", 0.0, kW, &s.ramp_up_w_per_s, false) ||
            !r.number("ramp_down_w_per_s", 0.0, kW, &s.ramp_down_w_per_s, false) ||
            !r.flag("optout_events", &optouts) || !r.flag("qos_violations", &qos) ||
            !r.flag("draw_excursions", &excursions))
            return err;
        if (step != std::floor(step)) {
            r.fail("'step' must be an integer");
            return err;
        }
        s.step = static_cast<std::int64_t>(step);
        s.on = on != 0;
        s.optout_events = static_cast<std::int64_t>(optouts);
        s.qos_violations = static_cast<std::int64_t>(qos);
        s.draw_excursions = static_cast<std::int64_t>(excursions);
        return DeviceMessage{s};
    }
    // Never echoed: an error carries nothing the device sent but its device and seq numbers
    // (docs/security.md).
    err.message = "unknown message type: 'type' must be hello, request, status or heartbeat";
    return err;
}

void append_error(const ProtocolError& e, std::string& out) {
    out += fmt::format(R"({{"type":"error","code":"{}","message":{})", to_string(e.code),
                       json(e.message).dump());
    if (e.device >= 0) out += fmt::format(R"(,"device":{})", e.device);
    if (e.seq >= 0) out += fmt::format(R"(,"seq":{})", e.seq);
    out += '}';
}

}  // namespace

namespace {

ParsedItem parse_item(const json& j, bool in_batch) {
    detail::Fields fields;
    if (!detail::fields_from_json(j, &fields)) {
        ProtocolError err;
        err.message =
            j.is_object() ? "a message has too many fields" : "a message must be a JSON object";
        return err;
    }
    return parse_item(fields, in_batch);
}

// The hot path: a frame exactly as our encoders write it, a single flat message or
// {"v":1,"type":"batch","items":[flat, ...]}, read without a DOM. False if the frame is
// anything else (then the full parser reads it and reports what is wrong).
bool parse_flat_frame(std::string_view text, std::size_t max_batch_items, ParsedFrame* f) {
    constexpr std::string_view kBatch = R"({"v":1,"type":"batch","items":[)";
    detail::Fields fields;
    std::size_t p = 0;
    if (text.substr(0, kBatch.size()) != kBatch) {
        if (!detail::scan_flat_object(text, &p, &fields) || p != text.size()) return false;
        // A single message that calls itself a batch without being one: the full parser.
        const auto type = fields.get("type");
        if (type.kind == detail::Value::Kind::kString && type.s == "batch") return false;
        f->batch = false;
        f->items.push_back(parse_item(fields, false));
        return true;
    }
    f->batch = true;
    p = kBatch.size();
    if (p < text.size() && text[p] == ']') {
        ++p;
    } else {
        for (;;) {
            if (f->items.size() == max_batch_items ||
                !detail::scan_flat_object(text, &p, &fields) || p >= text.size())
                return false;
            f->items.push_back(parse_item(fields, true));
            if (text[p] == ',') {
                ++p;
                continue;
            }
            if (text[p] != ']') return false;
            ++p;
            break;
        }
    }
    return p + 1 == text.size() && text[p] == '}';
}

}  // namespace

ParsedFrame parse_device_frame(std::string_view text, std::size_t max_batch_items) {
    ParsedFrame f;
    if (parse_flat_frame(text, max_batch_items, &f)) return f;
    f = ParsedFrame{};
    ProtocolError err;
    err.code = ErrorCode::kBadJson;
    if (!nesting_within(text, kMaxDepth)) {
        err.message = fmt::format("nesting deeper than {} levels", kMaxDepth);
        f.items.emplace_back(err);
        return f;
    }
    const json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded()) {
        err.message = "not valid JSON";
        f.items.emplace_back(err);
        return f;
    }
    const auto type = j.is_object() ? j.find("type") : j.end();
    if (type == j.end() || *type != "batch") {
        f.items.push_back(parse_item(j, false));
        return f;
    }
    f.batch = true;
    const auto v = j.find("v");
    const auto items = j.find("items");
    err.code = ErrorCode::kBadMessage;
    if (v == j.end() || !v->is_number_integer() || v->get<std::int64_t>() != kProtocolVersion) {
        err.code = ErrorCode::kUnsupportedVersion;
        err.message = fmt::format("'v' must be {}", kProtocolVersion);
    } else if (items == j.end() || !items->is_array()) {
        err.message = "a batch needs an array 'items'";
    } else if (items->size() > max_batch_items) {
        err.code = ErrorCode::kTooLarge;
        err.message = fmt::format("a batch carries at most {} items", max_batch_items);
    } else {
        f.items.reserve(items->size());
        for (const auto& item : *items) f.items.push_back(parse_item(item, true));
        return f;
    }
    f.items.emplace_back(err);
    return f;
}

void append_json(const ServerMessage& m, std::string& out) {
    std::visit(
        [&](const auto& x) {
            using T = std::decay_t<decltype(x)>;
            if constexpr (std::is_same_v<T, Welcome>) {
                out += fmt::format(
                    R"({{"type":"welcome","device":{},"vpp":{},"packet_s":{},"step_s":{}}})",
                    x.device, json(x.vpp).dump(), x.packet_s, x.step_s);
            } else if constexpr (std::is_same_v<T, Grant>) {
                out += fmt::format(
                    R"({{"type":"grant","device":{},"seq":{},"mode":"{}","packet_s":{}}})",
                    x.device, x.seq, to_string(x.mode), x.packet_s);
            } else if constexpr (std::is_same_v<T, Deny>) {
                out += fmt::format(R"({{"type":"deny","device":{},"seq":{}}})", x.device, x.seq);
            } else if constexpr (std::is_same_v<T, HeartbeatAck>) {
                out += fmt::format(R"({{"type":"heartbeat","server_time_s":{}}})", x.server_time_s);
            } else if constexpr (std::is_same_v<T, StepGo>) {
                out += fmt::format(R"({{"type":"step","step":{}}})", x.step);
            } else {
                append_error(x, out);
            }
        },
        m);
}

namespace {
template <typename Message>
std::string encode(std::span<const Message> messages, bool batch) {
    std::string out;
    if (!batch && messages.size() == 1) {
        append_json(messages.front(), out);
        // A single message carries the version inside it.
        out.insert(1, R"("v":1,)");
        return out;
    }
    out.reserve(64 + 320 * messages.size());  // a status takes about 300 bytes
    out = R"({"v":1,"type":"batch","items":[)";
    for (std::size_t i = 0; i < messages.size(); ++i) {
        if (i) out += ',';
        append_json(messages[i], out);
    }
    out += "]}";
    return out;
}
}  // namespace

std::string encode_frame(const std::vector<ServerMessage>& messages, bool batch) {
    return encode(std::span<const ServerMessage>(messages), batch);
}

void append_json(const DeviceMessage& m, std::string& out) {
    std::visit(
        [&](const auto& x) {
            using T = std::decay_t<decltype(x)>;
            if constexpr (std::is_same_v<T, Hello>) {
                out += fmt::format(R"({{"type":"hello","device":{},"kind":"{}","rating_kw":{})",
                                   x.device, to_string(x.kind), x.rating_kw);
                if (x.e_cap_j > 0.0) out += fmt::format(R"(,"e_cap_j":{})", x.e_cap_j);
                if (!x.vpp.empty()) out += fmt::format(R"(,"vpp":{})", json(x.vpp).dump());
                if (!x.token.empty()) out += fmt::format(R"(,"token":{})", json(x.token).dump());
                out += '}';
            } else if constexpr (std::is_same_v<T, Request>) {
                fmt::format_to(
                    std::back_inserter(out),
                    FMT_COMPILE(R"({{"type":"request","device":{},"seq":{},"mode":"{}","z":{}}})"),
                    x.device, x.seq, to_string(x.mode), x.z);
            } else if constexpr (std::is_same_v<T, Status>) {
                // {} prints the shortest text that reads back to the same double. Compiled
                // formats straight into the frame: a million of these go out each step.
                auto to = std::back_inserter(out);
                fmt::format_to(
                    to,
                    FMT_COMPILE(
                        R"({{"type":"status","device":{},"seq":{},"mode":"{}","on":{:d},"z":{},"p_w":{},"p_base_w":{},"e_j":{},"e_cap_j":{},"p_max_w":{},"p_min_w":{},"ramp_up_w_per_s":{},"ramp_down_w_per_s":{})"),
                    x.device, x.seq, to_string(x.mode), x.on ? 1 : 0, x.z, x.p_w, x.p_base_w, x.e_j,
                    x.e_cap_j, x.p_max_w, x.p_min_w, x.ramp_up_w_per_s, x.ramp_down_w_per_s);
                if (x.step >= 0) fmt::format_to(to, FMT_COMPILE(R"(,"step":{})"), x.step);
                if (x.optout_events)
                    fmt::format_to(to, FMT_COMPILE(R"(,"optout_events":{})"), x.optout_events);
                if (x.qos_violations)
                    fmt::format_to(to, FMT_COMPILE(R"(,"qos_violations":{})"), x.qos_violations);
                if (x.draw_excursions)
                    fmt::format_to(to, FMT_COMPILE(R"(,"draw_excursions":{})"), x.draw_excursions);
                out += '}';
            } else {
                out += R"({"type":"heartbeat"})";
            }
        },
        m);
}

std::string encode_device_frame(std::span<const DeviceMessage> messages, bool batch) {
    return encode(messages, batch);
}

std::string encode_device_frame(const std::vector<DeviceMessage>& messages, bool batch) {
    return encode(std::span<const DeviceMessage>(messages), batch);
}

bool parse_server_frame(std::string_view text,
                        std::vector<ServerMessage>& out,
                        std::string* error) {
    const json j = json::parse(text, nullptr, false);
    auto fail = [&](const std::string& why) {
        if (error) *error = why;
        return false;
    };
    if (j.is_discarded() || !j.is_object()) return fail("not a JSON object");
    auto one = [&](const json& m) {
        const std::string type = m.value("type", "");
        const auto device = m.value("device", std::uint32_t{0});
        const auto seq = m.value("seq", std::uint64_t{0});
        if (type == "grant") {
            out.push_back(Grant{device, seq,
                                m.value("mode", "charge") == "discharge" ? PacketMode::kDischarge
                                                                         : PacketMode::kCharge,
                                m.value("packet_s", 0.0)});
        } else if (type == "deny") {
            out.push_back(Deny{device, seq});
        } else if (type == "welcome") {
            out.push_back(Welcome{device, m.value("vpp", ""), m.value("packet_s", 0.0),
                                  m.value("step_s", 0.0)});
        } else if (type == "heartbeat") {
            out.push_back(HeartbeatAck{m.value("server_time_s", 0.0)});
        } else if (type == "step") {
            out.push_back(StepGo{m.value("step", std::int64_t{0})});
        } else if (type == "error") {
            ProtocolError e;
            const std::string code = m.value("code", "");
            for (int c = 0; c < kErrorCodeCount; ++c)
                if (code == to_string(static_cast<ErrorCode>(c)))
                    e.code = static_cast<ErrorCode>(c);
            e.message = m.value("message", "");
            e.device = m.value("device", std::int64_t{-1});
            e.seq = m.value("seq", std::int64_t{-1});
            out.push_back(e);
        } else {
            return false;
        }
        return true;
    };
    try {
        if (j.value("type", "") == "batch") {
            const auto it = j.find("items");
            if (it == j.end() || !it->is_array()) return fail("batch without items");
            for (const auto& m : *it)
                if (!m.is_object() || !one(m)) return fail("unknown item in a batch");
            return true;
        }
        return one(j) ? true : fail("unknown message type");
    } catch (const json::exception& e) {
        return fail(std::string("a field has the wrong type: ") + e.what());
    }
}

}  // namespace packetgrid::net
