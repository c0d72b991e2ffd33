// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: a message's fields, read either from a parsed nlohmann::json
// object or, on the hot path, straight from the text of a flat object (every value a
// number, a string without escapes, true, false or null). The device protocol's messages are
// all flat, so a batch of them is read without building a DOM; anything else makes the
// scanner give up and the caller use the full parser, so both paths accept the same frames.

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string_view>
#include <utility>

namespace packetgrid::net::detail {

struct Value {
    enum class Kind { kMissing, kUnsigned, kInteger, kFloat, kString, kOther };
    Kind kind = Kind::kMissing;
    std::uint64_t u = 0;
    std::int64_t i = 0;
    double d = 0.0;
    std::string_view s;
    bool is_number() const {
        return kind == Kind::kUnsigned || kind == Kind::kInteger || kind == Kind::kFloat;
    }
    /// The number as a double (nlohmann's get<double>() of the same text).
    double number() const {
        return kind == Kind::kUnsigned  ? static_cast<double>(u)
               : kind == Kind::kInteger ? static_cast<double>(i)
                                        : d;
    }
};

/// The fields of one object (at most kMaxFields; a later duplicate key wins, as in
/// nlohmann). String views point into the text or the json they were read from.
struct Fields {
    static constexpr int kMaxFields = 24;
    std::array<std::pair<std::string_view, Value>, kMaxFields> kv;
    // Each key's tag (tag_of): a lookup compares the text of a key only when the tags match,
    // which for the protocol's keys is when they are equal (a status has 15 fields, read by
    // name, a million times a step at a shard).
    std::array<std::uint32_t, kMaxFields> tags;
    int n = 0;
    static std::uint32_t tag_of(std::string_view k) {
        if (k.empty()) return 0;
        const auto c = [&](std::size_t i) {
            return static_cast<std::uint32_t>(static_cast<unsigned char>(k[i]));
        };
        return static_cast<std::uint32_t>(k.size() & 0xFF) | c(0) << 8 | c(k.size() - 1) << 16 |
               c(k.size() / 2) << 24;
    }
    void add(std::string_view key, const Value& v) {
        tags[static_cast<std::size_t>(n)] = tag_of(key);
        kv[static_cast<std::size_t>(n++)] = {key, v};
    }
    Value get(std::string_view key) const {
        const std::uint32_t t = tag_of(key);
        for (int k = n - 1; k >= 0; --k)
            if (tags[static_cast<std::size_t>(k)] == t &&
                kv[static_cast<std::size_t>(k)].first == key)
                return kv[static_cast<std::size_t>(k)].second;
        return {};
    }
};

/// False if `j` is not an object or has more than kMaxFields members.
bool fields_from_json(const nlohmann::json& j, Fields* out);

/// Scans the flat object starting at text[*pos] == '{' and leaves *pos after its '}'.
/// False if it is not a flat object this scanner reads exactly (the caller then uses the
/// full parser on the whole frame).
bool scan_flat_object(std::string_view text, std::size_t* pos, Fields* out);

}  // namespace packetgrid::net::detail
