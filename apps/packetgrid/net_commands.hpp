// SPDX-License-Identifier: MIT
#pragma once
// The networked layout's subcommands: vpp-server, emulate, hil and bridge.

#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>
#include <vector>

struct NetArgs {
    CLI::App* server_cmd = nullptr;
    CLI::App* aggregator_cmd = nullptr;
    CLI::App* emulate_cmd = nullptr;
    std::string scenario, vpp;
    // vpp-server
    std::string address = "127.0.0.1";
    std::uint16_t port = 8750;
    std::string tls_cert, tls_key, db, state;
    bool allow_plaintext = false, open_devices = false;
    double max_device_rate = 100.0, report_deadline_s = 10.0;
    // scale-out: a shard "I/N" of vpp-server, the aggregator's shard count, the broker
    std::string shard, nats_url, nats_ca;
    std::string web_root;  // the dashboard from a folder (development)
    int shards = 0;
    bool mqtt_devices = false;
    // emulate over MQTT: the broker's MQTT listener (host:port)
    std::string transport = "ws", mqtt;
    // emulate: one server, or a sharded VPP's shards in shard order
    std::vector<std::string> servers;
    std::string tls_ca, tokens;
    double speed = 1.0;
    bool unpaced = false;
    double duration_s = 0.0;
    int connections = 1;
    std::int64_t steps = 0;
    std::vector<std::string> overrides;
    bool quiet = false;
    bool lockstep = false;
    double max_rate = 200000.0;
};
void add_net_commands(CLI::App& app, NetArgs& args);
int run_vpp_server(const NetArgs& args);
int run_aggregator(const NetArgs& args);
int run_emulate(const NetArgs& args);

struct HilArgs {
    CLI::App* hil_cmd = nullptr;
    CLI::App* bridge_cmd = nullptr;
    std::string scenario, out;
    bool lockstep = false, quiet = false, tls = false;
    double speed = 1.0;
    int connections = 2;
    double latency_ms = 0.0, quantum_mw = 0.0;
    std::uint16_t listen_port = 8751;
    std::string bridge_server = "ws://127.0.0.1:8750", tls_ca;  ///< bridge
    std::uint16_t server_port = 0;                              ///< hil: 0 picks a free one
    std::string operator_token_file, viewer_token_file, state;
    bool dashboard = false;  ///< hil: print the dashboard's URL and how to sign in
    std::vector<std::string> overrides;
    // scale-out: shards of the fleet VPP (0: one whole server), an existing broker, or a
    // local cluster of this many nodes
    int shards = 0, nats_cluster = 1;
    std::string nats_url, transport = "ws";
};
void add_hil_commands(CLI::App& app, HilArgs& args);
int run_hil(const HilArgs& args);
int run_bridge_command(const HilArgs& args);
