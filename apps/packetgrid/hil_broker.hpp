// SPDX-License-Identifier: MIT
#pragma once
// The broker `hil` starts for a sharded run: one NATS node, or a cluster of three, on
// loopback, each from a configuration file in hil's private folder (0600) that holds its
// users (packetgrid/hil/broker_config.hpp) and, for a cluster, the routes' own credential,
// so that neither a client nor a route joins without a password.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "packetgrid/hil/broker_config.hpp"

struct LocalBrokerPlan {
    int nodes = 1;
    bool mqtt = false;  ///< an MQTT listener on the (single) node, for devices
    std::vector<packetgrid::hil::BrokerUser> users;
};

struct LocalBroker {
    std::vector<std::vector<std::string>> node_commands;  ///< one nats-server command per node
    std::vector<std::uint16_t> client_ports;
    std::uint16_t mqtt_port = 0;
    std::string url;  ///< the nodes' client URLs, comma-separated
};

/// Writes each node's configuration into `dir` and says how to start the nodes. Throws
/// core::IoError if a file cannot be written, core::ConfigError for a user it cannot quote.
LocalBroker plan_local_broker(const std::filesystem::path& dir,
                              const std::string& nats_server,
                              const LocalBrokerPlan& plan);

/// The environment entries that give a child process its broker identity.
std::vector<std::string> broker_identity_env(const packetgrid::hil::BrokerUser& user);
