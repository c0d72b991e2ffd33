// SPDX-License-Identifier: MIT
#pragma once
// The NATS server configuration of a sharded VPP (docs/scale-out.md, "The broker's users"):
// one user per process (the aggregator, each shard) and, with devices over MQTT, one per
// device, each allowed only its own subjects (net/broker_subjects.hpp), so that nobody else
// on the host can publish a shard's report or read a device's frames. `hil` writes it into
// its private folder; a deployment writes its own in the same shape.

#include <cstdint>
#include <string>
#include <vector>

#include "packetgrid/net/broker_subjects.hpp"

namespace packetgrid::hil {

struct BrokerUser {
    std::string name, password;
    net::BrokerPermissions permissions;
};

/// What the users of a sharded VPP's broker are made from.
struct BrokerUsersSpec {
    std::vector<std::string> vpps;  ///< every sharded VPP's name
    int shards = 1;
    /// Devices that reach their shard over MQTT: their VPP (the first of `vpps`), id and token.
    std::vector<std::pair<std::uint32_t, std::string>> mqtt_devices;
};

/// The aggregator ("aggregator"), each shard ("shard-<i>") with a fresh random password,
/// and each MQTT device (user: its id, password: its token).
std::vector<BrokerUser> sharded_vpp_users(const BrokerUsersSpec& spec);

/// nats-server's `authorization { users = [...] }` block for `users`. Throws
/// core::ConfigError for a name or password that is not a plain token (letters, digits,
/// '_', '-'), which the configuration could not quote safely.
std::string nats_authorization(const std::vector<BrokerUser>& users);

}  // namespace packetgrid::hil
