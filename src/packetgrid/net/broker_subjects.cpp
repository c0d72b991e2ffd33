// SPDX-License-Identifier: MIT
#include "packetgrid/net/broker_subjects.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <vector>

namespace packetgrid::net {

namespace {

constexpr int kMaxShards = 1024;

// A shard index as written by fmt ("0", "17"): no sign, no leading zero, below kMaxShards.
int shard_index(std::string_view s) {
    int v = -1;
    if (s.empty() || s.size() > 4 || (s.size() > 1 && s[0] == '0')) return -1;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    return ec == std::errc() && end == s.data() + s.size() && v < kMaxShards ? v : -1;
}

std::vector<std::string_view> tokens(std::string_view subject) {
    std::vector<std::string_view> out;
    for (std::size_t start = 0;;) {
        const std::size_t dot = subject.find('.', start);
        out.push_back(subject.substr(start, dot - start));
        if (dot == std::string_view::npos) return out;
        start = dot + 1;
    }
}

}  // namespace

std::string shard_report_subject(const std::string& vpp, int shard) {
    return fmt::format("pg.v1.{}.shard.{}.report", vpp, shard);
}
std::string shard_entries_subject(const std::string& vpp, int shard) {
    return fmt::format("pg.v1.{}.shard.{}.entries", vpp, shard);
}
std::string query_subject(const std::string& vpp) {
    return fmt::format("pg.v1.{}.agg.query", vpp);
}
std::string cutoff_subject(const std::string& vpp) {
    return fmt::format("pg.v1.{}.agg.cutoff", vpp);
}
std::string shard_wildcard(const std::string& vpp) {
    return fmt::format("pg.v1.{}.shard.>", vpp);
}

std::string device_up_topic(const std::string& vpp, int shard, const std::string& client) {
    return fmt::format("pg/v1/{}/dev/{}/{}/up", vpp, shard, client);
}
std::string device_down_topic(const std::string& vpp, int shard, const std::string& client) {
    return fmt::format("pg/v1/{}/dev/{}/{}/down", vpp, shard, client);
}
std::string device_up_subject(const std::string& vpp, int shard, const std::string& client) {
    return fmt::format("pg.v1.{}.dev.{}.{}.up", vpp, shard, client);
}
std::string device_up_wildcard(const std::string& vpp, int shard) {
    return device_up_subject(vpp, shard, "*");
}
std::string device_down_subject(std::string_view up_subject) {
    std::string down(up_subject.substr(0, up_subject.size() - std::string_view("up").size()));
    return down + "down";
}
std::string shard_online_topic(const std::string& vpp, int shard) {
    return fmt::format("pg/v1/{}/shard/{}/online", vpp, shard);
}
std::string shard_online_subject(const std::string& vpp, int shard) {
    return fmt::format("pg.v1.{}.shard.{}.online", vpp, shard);
}

BrokerPermissions shard_permissions(const std::vector<std::string>& vpps, int shard) {
    BrokerPermissions p;
    for (const std::string& v : vpps) {
        p.publish.push_back(fmt::format("pg.v1.{}.shard.{}.>", v, shard));
        p.publish.push_back(device_down_subject(device_up_wildcard(v, shard)));
        p.subscribe.push_back(query_subject(v));
        p.subscribe.push_back(cutoff_subject(v));
        p.subscribe.push_back(device_up_wildcard(v, shard));
    }
    return p;
}

BrokerPermissions aggregator_permissions(const std::vector<std::string>& vpps) {
    BrokerPermissions p;
    for (const std::string& v : vpps) {
        p.publish.push_back(query_subject(v));
        p.publish.push_back(cutoff_subject(v));
        p.subscribe.push_back(shard_wildcard(v));
    }
    return p;
}

std::string device_link_client(std::uint32_t device) {
    return fmt::format("d{}", device);
}
std::string carried_link_client(std::uint32_t first_device) {
    return fmt::format("l{}", first_device);
}

BrokerPermissions device_permissions(const std::string& vpp, int shard, std::uint32_t device) {
    BrokerPermissions p;
    for (const std::string& client : {device_link_client(device), carried_link_client(device)}) {
        const std::string up = device_up_subject(vpp, shard, client);
        p.publish.push_back(up);
        p.subscribe.push_back(device_down_subject(up));
    }
    p.subscribe.push_back(shard_online_subject(vpp, shard));
    return p;
}

bool is_subject_token(std::string_view s) {
    return !s.empty() && s.size() <= 64 && std::all_of(s.begin(), s.end(), [](char c) {
        return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
               c == '_' || c == '-';
    });
}

BrokerSubject parse_broker_subject(std::string_view subject) {
    using Kind = BrokerSubject::Kind;
    BrokerSubject out;
    const std::vector<std::string_view> t = tokens(subject);
    if (t.size() < 5 || t[0] != "pg" || t[1] != "v1" || !is_subject_token(t[2])) return out;
    const std::string_view what = t[3];
    Kind kind = Kind::kOther;
    int shard = -1;
    std::string_view client;
    if (what == "agg" && t.size() == 5) {
        kind = t[4] == "query" ? Kind::kQuery : t[4] == "cutoff" ? Kind::kCutoff : Kind::kOther;
    } else if (what == "shard" && t.size() == 6) {
        shard = shard_index(t[4]);
        kind = t[5] == "report"    ? Kind::kShardReport
               : t[5] == "entries" ? Kind::kShardEntries
               : t[5] == "online"  ? Kind::kShardOnline
                                   : Kind::kOther;
    } else if (what == "dev" && t.size() == 7 && is_subject_token(t[5])) {
        shard = shard_index(t[4]);
        client = t[5];
        kind = t[6] == "up" ? Kind::kDeviceUp : t[6] == "down" ? Kind::kDeviceDown : Kind::kOther;
    }
    if (kind == Kind::kOther || (what != "agg" && shard < 0)) return out;
    out.kind = kind;
    out.vpp = std::string(t[2]);
    out.shard = shard;
    out.client = std::string(client);
    return out;
}

}  // namespace packetgrid::net
