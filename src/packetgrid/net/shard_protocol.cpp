// SPDX-License-Identifier: MIT
#include "packetgrid/net/shard_protocol.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <limits>
#include <nlohmann/json.hpp>

#include "packetgrid/net/broker_subjects.hpp"

namespace packetgrid::net {

namespace {

using nlohmann::json;
constexpr std::int64_t kMaxShards = 1024;
constexpr std::int64_t kInt64Max = std::numeric_limits<std::int64_t>::max();
constexpr std::int64_t kInt64Min = std::numeric_limits<std::int64_t>::min();
// Bounds that keep every sum the aggregator forms over up to kMaxShards shards inside an
// int64 (a hostile probe overflowed the totals with two entries of INT64_MAX): a shard holds
// at most 2^32 devices (the protocol's device ids), its requests at most 2^52 uW (4.5 GW)
// in all, one request at most 2^40 uW (1.1 GW), as many requests as devices. 1024 shards then
// sum to below 2^63.
constexpr std::int64_t kMaxShardDevices = std::int64_t{1} << 32;
constexpr std::int64_t kMaxShardPowerUw = std::int64_t{1} << 52;
constexpr std::int64_t kMaxRequestPowerUw = std::int64_t{1} << 40;

// The step sums' fields by name, for both directions of the wire.
template <class F>
void for_each_sum(pem::StepSums& s, F f) {
    f("p_w", s.p_w.units);
    f("p_base_w", s.p_base_w.units);
    f("e_j", s.e_j.units);
    f("p_on_w", s.p_on_w.units);
    f("p_max_w", s.p_max_w.units);
    f("p_min_w", s.p_min_w.units);
    f("ramp_up_w_per_s", s.ramp_up_w_per_s.units);
    f("ramp_down_w_per_s", s.ramp_down_w_per_s.units);
    f("grid_in_j", s.grid_in_j.units);
    f("standby_j", s.standby_j.units);
    f("draw_j", s.draw_j.units);
    f("conversion_j", s.conversion_j.units);
    f("devices_on", s.devices_on);
    f("opted_out", s.opted_out);
    f("optout_events", s.optout_events);
    f("expiries", s.expiries);
    f("qos_violations", s.qos_violations);
    f("draw_excursions", s.draw_excursions);
}

// Reading one message: the first problem is kept, later reads are no-ops.
class Reader {
  public:
    Reader(std::string_view text, const char* type, std::string* why) : why_(why) {
        j_ = json::parse(text, nullptr, false);
        ok_ = true;
        if (j_.is_discarded() || !j_.is_object())
            fail("not a JSON object");
        else if (!j_.contains("type") || j_["type"] != type)
            fail(fmt::format("'type' is not \"{}\"", type));
    }
    bool ok() const { return ok_; }
    const json& at(const char* key) const { return j_.at(key); }
    bool has(const char* key) const { return j_.contains(key); }
    void fail(const std::string& what) {
        if (ok_) *why_ = what;
        ok_ = false;
    }
    template <class T>
    void integer(const json& j, const char* key, std::int64_t lo, std::int64_t hi, T* out) {
        if (!ok_) return;
        if (!j.contains(key) || !j[key].is_number_integer())
            return fail(fmt::format("'{}' missing or not an integer", key));
        const auto v = j[key].get<std::int64_t>();
        if (v < lo || v > hi)
            return fail(fmt::format("'{}' = {} outside [{}, {}]", key, v, lo, hi));
        *out = static_cast<T>(v);
    }
    void vpp(std::string* out) {
        if (!ok_) return;
        if (!j_.contains("vpp") || !j_["vpp"].is_string() ||
            !is_subject_token(j_["vpp"].get<std::string>()))
            return fail("'vpp' missing or not a name of letters, digits, '_' and '-'");
        *out = j_["vpp"].get<std::string>();
    }
    const json& root() const { return j_; }

  private:
    json j_;
    std::string* why_;
    bool ok_ = false;
};

json requests_json(const std::vector<pem::KeyedRequest>& rs) {
    json a = json::array();
    for (const auto& r : rs) a.push_back({r.key, r.device, r.power_uw});
    return a;
}

}  // namespace

int shard_of_device(std::uint32_t device, int shards) {
    // splitmix64's finalizer: consecutive ids land on shards independently of each other.
    std::uint64_t z = std::uint64_t{device} + 0x9e3779b97f4a7c15ULL;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return static_cast<int>(z % static_cast<std::uint64_t>(shards));
}

std::string encode(const ShardReport& m) {
    json sums = json::object();
    pem::StepSums s = m.sums;
    for_each_sum(s, [&](const char* k, std::int64_t v) { sums[k] = v; });
    // Sparse: [direction, bucket, count, power_uw] for the buckets with requests.
    json totals = json::array();
    for (std::size_t i = 0; i < m.totals.count.size(); ++i)
        if (m.totals.count[i] != 0)
            totals.push_back({i / pem::kPriorityBuckets, i % pem::kPriorityBuckets,
                              m.totals.count[i], m.totals.power_uw[i]});
    return json{{"type", "shard_report"},   {"vpp", m.vpp},         {"shard", m.shard},
                {"shards", m.shards},       {"step", m.step},       {"sums", sums},
                {"e_cap_j", m.e_cap.units}, {"devices", m.devices}, {"missing", m.missing},
                {"totals", totals}}
        .dump();
}

std::string encode(const CutoffQuery& m) {
    return json{{"type", "cutoff_query"},
                {"vpp", m.vpp},
                {"step", m.step},
                {"charge", m.charge},
                {"bucket", m.bucket}}
        .dump();
}

std::string encode(const BucketEntries& m) {
    return json{{"type", "bucket_entries"},
                {"vpp", m.vpp},
                {"shard", m.shard},
                {"step", m.step},
                {"charge", m.charge},
                {"bucket", m.bucket},
                {"requests", requests_json(m.requests)}}
        .dump();
}

std::string encode(const CutoffDecision& m) {
    const pem::GrantCutoff& c = m.cutoff;
    return json{{"type", "cutoff"},   {"vpp", m.vpp},
                {"step", m.step},     {"kind", static_cast<int>(c.kind)},
                {"charge", c.charge}, {"everything", c.everything},
                {"key", c.key},       {"device", c.device},
                {"absent", m.absent}}
        .dump();
}

bool parse_shard_report(std::string_view text, ShardReport* out, std::string* why) {
    why->clear();
    Reader r(text, "shard_report", why);
    ShardReport m;
    r.vpp(&m.vpp);
    r.integer(r.root(), "shards", 1, kMaxShards, &m.shards);
    r.integer(r.root(), "shard", 0, m.shards - 1, &m.shard);
    r.integer(r.root(), "step", 0, kInt64Max, &m.step);
    r.integer(r.root(), "e_cap_j", 0, kInt64Max, &m.e_cap.units);
    r.integer(r.root(), "devices", 0, kMaxShardDevices, &m.devices);
    r.integer(r.root(), "missing", 0, m.devices, &m.missing);
    if (r.ok() && (!r.has("sums") || !r.at("sums").is_object())) r.fail("'sums' not an object");
    if (r.ok())
        for_each_sum(m.sums, [&](const char* k, std::int64_t& v) {
            r.integer(r.at("sums"), k, kInt64Min, kInt64Max, &v);
        });
    if (r.ok() && (!r.has("totals") || !r.at("totals").is_array())) r.fail("'totals' not an array");
    if (!r.ok()) return false;
    std::int64_t requests = 0, power_uw = 0;
    for (const json& e : r.at("totals")) {
        if (!e.is_array() || e.size() != 4 ||
            !std::all_of(e.begin(), e.end(), [](const json& x) { return x.is_number_integer(); }))
            return r.fail("a 'totals' entry is not [direction, bucket, count, power_uw]"), false;
        const auto dir = e[0].get<std::int64_t>(), bucket = e[1].get<std::int64_t>();
        const auto count = e[2].get<std::int64_t>(), power = e[3].get<std::int64_t>();
        if (dir < 0 || dir > 1 || bucket < 0 || bucket >= pem::kPriorityBuckets || count <= 0 ||
            count > kMaxShardDevices || power < 0 || power > kMaxShardPowerUw)
            return r.fail(fmt::format("'totals' entry [{}, {}, {}, {}] out of range", dir, bucket,
                                      count, power)),
                   false;
        const auto i = static_cast<std::size_t>(dir * pem::kPriorityBuckets + bucket);
        // Each term is below 2^53, so the sums cannot overflow before they are checked.
        m.totals.count[i] += count;
        m.totals.power_uw[i] += power;
        requests += count;
        power_uw += power;
        // Not bounded by `devices` (those online at the step's close): a device that left
        // after its request still has it counted.
        if (requests > kMaxShardDevices || power_uw > kMaxShardPowerUw)
            return r.fail(fmt::format("'totals' add up to {} requests of {} uW, more than a "
                                      "shard can hold (2^32, 2^52)",
                                      requests, power_uw)),
                   false;
    }
    *out = std::move(m);
    return true;
}

bool parse_cutoff_query(std::string_view text, CutoffQuery* out, std::string* why) {
    why->clear();
    Reader r(text, "cutoff_query", why);
    CutoffQuery m;
    r.vpp(&m.vpp);
    r.integer(r.root(), "step", 0, kInt64Max, &m.step);
    r.integer(r.root(), "bucket", 0, pem::kPriorityBuckets - 1, &m.bucket);
    if (r.ok() && (!r.has("charge") || !r.at("charge").is_boolean())) r.fail("'charge' not a bool");
    if (!r.ok()) return false;
    m.charge = r.at("charge").get<bool>();
    *out = std::move(m);
    return true;
}

bool parse_bucket_entries(std::string_view text, BucketEntries* out, std::string* why) {
    why->clear();
    Reader r(text, "bucket_entries", why);
    BucketEntries m;
    r.vpp(&m.vpp);
    r.integer(r.root(), "shard", 0, kMaxShards - 1, &m.shard);
    r.integer(r.root(), "step", 0, kInt64Max, &m.step);
    r.integer(r.root(), "bucket", 0, pem::kPriorityBuckets - 1, &m.bucket);
    if (r.ok() && (!r.has("charge") || !r.at("charge").is_boolean())) r.fail("'charge' not a bool");
    if (r.ok() && (!r.has("requests") || !r.at("requests").is_array()))
        r.fail("'requests' not an array");
    if (!r.ok()) return false;
    m.charge = r.at("charge").get<bool>();
    std::int64_t power_uw = 0;
    for (const json& e : r.at("requests")) {
        if (!e.is_array() || e.size() != 3 || !e[0].is_number_unsigned() ||
            !e[1].is_number_unsigned() || !e[2].is_number_integer() ||
            e[1].get<std::uint64_t>() > std::numeric_limits<std::uint32_t>::max() ||
            e[2].get<std::int64_t>() == 0 || e[2].get<std::int64_t>() < -kMaxRequestPowerUw ||
            e[2].get<std::int64_t>() > kMaxRequestPowerUw)
            return r.fail("a request is not [key, device, power_uw] (0 < |power| <= 2^40)"), false;
        const auto power = e[2].get<std::int64_t>();
        power_uw += power < 0 ? -power : power;
        if (power_uw > kMaxShardPowerUw)
            return r.fail("the requests add up to more than 2^52 uW"), false;
        m.requests.push_back({e[0].get<std::uint64_t>(), e[1].get<std::uint32_t>(), power});
    }
    *out = std::move(m);
    return true;
}

bool parse_cutoff_decision(std::string_view text, CutoffDecision* out, std::string* why) {
    why->clear();
    Reader r(text, "cutoff", why);
    CutoffDecision m;
    int kind = 0;
    r.vpp(&m.vpp);
    r.integer(r.root(), "step", 0, kInt64Max, &m.step);
    r.integer(r.root(), "kind", 0, static_cast<int>(pem::CutoffRule::Kind::kAll), &kind);
    r.integer(r.root(), "device", 0, std::numeric_limits<std::uint32_t>::max(), &m.cutoff.device);
    for (const char* k : {"charge", "everything"})
        if (r.ok() && (!r.has(k) || !r.at(k).is_boolean()))
            r.fail(fmt::format("'{}' not a bool", k));
    if (r.ok() && (!r.has("key") || !r.at("key").is_number_unsigned()))
        r.fail("'key' not an unsigned integer");
    if (r.ok() && (!r.has("absent") || !r.at("absent").is_array() ||
                   r.at("absent").size() > static_cast<std::size_t>(kMaxShards)))
        r.fail("'absent' not an array of shards");
    if (!r.ok()) return false;
    for (const json& e : r.at("absent")) {
        if (!e.is_number_integer() || e.get<std::int64_t>() < 0 ||
            e.get<std::int64_t>() >= kMaxShards)
            return r.fail("an 'absent' entry is not a shard index"), false;
        m.absent.push_back(e.get<int>());
    }
    m.cutoff.kind = static_cast<pem::CutoffRule::Kind>(kind);
    m.cutoff.charge = r.at("charge").get<bool>();
    m.cutoff.everything = r.at("everything").get<bool>();
    m.cutoff.key = r.at("key").get<std::uint64_t>();
    *out = std::move(m);
    return true;
}

}  // namespace packetgrid::net
