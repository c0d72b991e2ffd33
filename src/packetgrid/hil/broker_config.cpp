// SPDX-License-Identifier: MIT
#include "packetgrid/hil/broker_config.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/credentials.hpp"
#include "packetgrid/net/shard_protocol.hpp"

namespace packetgrid::hil {

namespace {

// What the configuration holds unquoted-safe: subject tokens, and NATS wildcards between
// the dots of a subject.
bool is_subject_pattern(const std::string& s) {
    for (std::size_t start = 0;;) {
        const std::size_t dot = std::min(s.find('.', start), s.size());
        const std::string_view t = std::string_view(s).substr(start, dot - start);
        if (t != "*" && t != ">" && !net::is_subject_token(t)) return false;
        if (dot == s.size()) return true;
        start = dot + 1;
    }
}

std::string quoted_list(const std::vector<std::string>& subjects) {
    std::string out;
    for (const std::string& s : subjects) {
        if (!is_subject_pattern(s))
            throw core::ConfigError(fmt::format("broker permissions: '{}' is not a subject", s));
        out += fmt::format("{}\"{}\"", out.empty() ? "" : ", ", s);
    }
    return out;
}

}  // namespace

std::vector<BrokerUser> sharded_vpp_users(const BrokerUsersSpec& spec) {
    std::vector<BrokerUser> users;
    users.push_back({"aggregator", net::random_token(), net::aggregator_permissions(spec.vpps)});
    for (int i = 0; i < spec.shards; ++i)
        users.push_back({fmt::format("shard-{}", i), net::random_token(),
                         net::shard_permissions(spec.vpps, i)});
    for (const auto& [id, token] : spec.mqtt_devices)
        users.push_back({std::to_string(id), token,
                         net::device_permissions(spec.vpps.front(),
                                                 net::shard_of_device(id, spec.shards), id)});
    return users;
}

std::string nats_authorization(const std::vector<BrokerUser>& users) {
    std::string out = "authorization {\n  users = [\n";
    for (const BrokerUser& u : users) {
        if (!net::is_subject_token(u.name) || !net::is_subject_token(u.password))
            throw core::ConfigError(fmt::format(
                "broker user '{}': a name and password of letters, digits, '_' and '-' only",
                u.name));
        out += fmt::format(
            "    {{user: \"{}\", password: \"{}\", permissions: {{publish: {{allow: [{}]}}, "
            "subscribe: {{allow: [{}]}}}}}}\n",
            u.name, u.password, quoted_list(u.permissions.publish),
            quoted_list(u.permissions.subscribe));
    }
    return out + "  ]\n}\n";
}

}  // namespace packetgrid::hil
