// SPDX-License-Identifier: MIT
// The fast path of the device frame parser against the full one: whatever flat object the
// scanner reads, nlohmann reads too, with the same fields and values, bit for bit (the
// scanner's reason to exist is to be the full parser, faster).
#include <cstdint>
#include <cstring>
#include <string_view>

#include "fuzz_check.hpp"
#include "packetgrid/net/detail/flat_json.hpp"

using packetgrid::net::detail::Fields;
using packetgrid::net::detail::Value;

namespace {

bool same(const Value& a, const Value& b) {
    if (a.kind != b.kind) return false;
    switch (a.kind) {
        case Value::Kind::kUnsigned:
            return a.u == b.u;
        case Value::Kind::kInteger:
            return a.i == b.i;
        case Value::Kind::kFloat:
            return std::memcmp(&a.d, &b.d, sizeof a.d) == 0;
        case Value::Kind::kString:
            return a.s == b.s;
        default:
            return true;
    }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    std::size_t pos = 0;
    Fields fast;
    if (!packetgrid::net::detail::scan_flat_object(text, &pos, &fast) || pos != text.size())
        return 0;
    const auto j = nlohmann::json::parse(text, nullptr, false);
    PG_FUZZ_CHECK(!j.is_discarded() && j.is_object(), "a flat object is JSON");
    Fields full;
    if (!packetgrid::net::detail::fields_from_json(j, &full)) return 0;
    for (int k = 0; k < fast.n; ++k) {
        const auto key = fast.kv[static_cast<std::size_t>(k)].first;
        PG_FUZZ_CHECK(same(fast.get(key), full.get(key)), "both parsers read a field alike");
    }
    for (int k = 0; k < full.n; ++k)
        PG_FUZZ_CHECK(
            fast.get(full.kv[static_cast<std::size_t>(k)].first).kind != Value::Kind::kMissing,
            "the scanner sees every key");
    return 0;
}
