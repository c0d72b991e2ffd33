// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/flat_json.hpp"

#include <charconv>

namespace packetgrid::net::detail {

bool fields_from_json(const nlohmann::json& j, Fields* out) {
    if (!j.is_object() || j.size() > static_cast<std::size_t>(Fields::kMaxFields)) return false;
    out->n = 0;
    for (auto it = j.begin(); it != j.end(); ++it) {
        Value v;
        const auto& x = it.value();
        if (x.is_number_unsigned()) {
            v.kind = Value::Kind::kUnsigned;
            v.u = x.get<std::uint64_t>();
        } else if (x.is_number_integer()) {
            v.kind = Value::Kind::kInteger;
            v.i = x.get<std::int64_t>();
        } else if (x.is_number_float()) {
            v.kind = Value::Kind::kFloat;
            v.d = x.get<double>();
        } else if (x.is_string()) {
            v.kind = Value::Kind::kString;
            v.s = x.get_ref<const std::string&>();
        } else {
            v.kind = Value::Kind::kOther;
        }
        out->add(it.key(), v);
    }
    return true;
}

namespace {

bool is_digit(char c) {
    return c >= '0' && c <= '9';
}

void skip_space(std::string_view t, std::size_t* p) {
    while (*p < t.size() && (t[*p] == ' ' || t[*p] == '\t' || t[*p] == '\n' || t[*p] == '\r')) ++*p;
}

// A string without escapes or control characters; *p at its opening quote.
bool scan_string(std::string_view t, std::size_t* p, std::string_view* out) {
    const std::size_t start = ++*p;
    while (*p < t.size() && t[*p] != '"') {
        const auto c = static_cast<unsigned char>(t[*p]);
        if (c == '\\' || c < 0x20 || c >= 0x80) return false;  // escapes, UTF-8: full parser
        ++*p;
    }
    if (*p >= t.size()) return false;
    *out = t.substr(start, *p - start);
    ++*p;
    return true;
}

// A JSON number (RFC 8259 grammar), classified as nlohmann does.
bool scan_number(std::string_view t, std::size_t* p, Value* v) {
    const std::size_t start = *p;
    bool negative = false, fraction = false;
    if (t[*p] == '-') {
        negative = true;
        ++*p;
    }
    if (*p >= t.size() || !is_digit(t[*p])) return false;
    if (t[*p] == '0') {
        ++*p;
    } else {
        while (*p < t.size() && is_digit(t[*p])) ++*p;
    }
    if (*p < t.size() && t[*p] == '.') {
        fraction = true;
        ++*p;
        if (*p >= t.size() || !is_digit(t[*p])) return false;
        while (*p < t.size() && is_digit(t[*p])) ++*p;
    }
    if (*p < t.size() && (t[*p] == 'e' || t[*p] == 'E')) {
        fraction = true;
        ++*p;
        if (*p < t.size() && (t[*p] == '+' || t[*p] == '-')) ++*p;
        if (*p >= t.size() || !is_digit(t[*p])) return false;
        while (*p < t.size() && is_digit(t[*p])) ++*p;
    }
    const char* first = t.data() + start;
    const char* last = t.data() + *p;
    if (!fraction && !negative) {
        v->kind = Value::Kind::kUnsigned;
        return std::from_chars(first, last, v->u).ec == std::errc{};  // overflow: full parser
    }
    if (!fraction) {
        v->kind = Value::Kind::kInteger;
        return std::from_chars(first, last, v->i).ec == std::errc{};
    }
    v->kind = Value::Kind::kFloat;
    // Correctly rounded, as the full parser's strtod: the same text gives the same double.
    const auto r = std::from_chars(first, last, v->d);
    return r.ec == std::errc{} && r.ptr == last;
}

bool scan_literal(std::string_view t, std::size_t* p, std::string_view word) {
    if (t.substr(*p, word.size()) != word) return false;
    *p += word.size();
    return true;
}

}  // namespace

bool scan_flat_object(std::string_view t, std::size_t* pos, Fields* out) {
    std::size_t p = *pos;
    if (p >= t.size() || t[p] != '{') return false;
    ++p;
    out->n = 0;
    skip_space(t, &p);
    if (p < t.size() && t[p] == '}') {
        *pos = p + 1;
        return true;
    }
    for (;;) {
        skip_space(t, &p);
        if (p >= t.size() || t[p] != '"' || out->n == Fields::kMaxFields) return false;
        std::string_view key;
        if (!scan_string(t, &p, &key)) return false;
        skip_space(t, &p);
        if (p >= t.size() || t[p] != ':') return false;
        ++p;
        skip_space(t, &p);
        if (p >= t.size()) return false;
        Value v;
        const char c = t[p];
        if (c == '"') {
            v.kind = Value::Kind::kString;
            if (!scan_string(t, &p, &v.s)) return false;
        } else if (c == '-' || is_digit(c)) {
            if (!scan_number(t, &p, &v)) return false;
        } else if (c == 't' || c == 'f' || c == 'n') {
            v.kind = Value::Kind::kOther;
            if (!scan_literal(t, &p, c == 't' ? "true" : c == 'f' ? "false" : "null")) return false;
        } else {
            return false;  // a nested object or array: not a flat message
        }
        out->add(key, v);
        skip_space(t, &p);
        if (p >= t.size()) return false;
        if (t[p] == ',') {
            ++p;
            continue;
        }
        if (t[p] != '}') return false;
        *pos = p + 1;
        return true;
    }
}

}  // namespace packetgrid::net::detail
