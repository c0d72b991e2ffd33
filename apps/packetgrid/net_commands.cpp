// SPDX-License-Identifier: MIT
// `packetgrid vpp-server` and `packetgrid emulate` (docs/protocol.md).
#include "net_commands.hpp"

#include <fmt/format.h>
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <thread>

#include "cli_options.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/percentile.hpp"
#include "packetgrid/core/thread_pool.hpp"
#include "packetgrid/hil/server_layout.hpp"
#include "packetgrid/net/credentials.hpp"
#include "packetgrid/net/emulator.hpp"
#include "packetgrid/net/vpp_server.hpp"
#include "packetgrid/pem/fleet_vpp.hpp"
#include "packetgrid/sim/engine.hpp"
#include "packetgrid/sim/scenario.hpp"

namespace pg = packetgrid;

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) {
    g_stop = true;
}

// A socket per device connection: lift the soft open-file limit to the hard one.
void lift_open_file_limit() {
    rlimit files{};
    if (getrlimit(RLIMIT_NOFILE, &files) == 0 && files.rlim_cur < files.rlim_max) {
        files.rlim_cur = files.rlim_max;
        setrlimit(RLIMIT_NOFILE, &files);
    }
}

// Lockstep: each coordinator starts with the memory the in-process burn-in leaves it (the
// predictive rule's ledger), from the same burn-in run here.
struct WarmCoordinators {
    pg::core::ThreadPool pool{0};
    std::vector<std::unique_ptr<pg::pem::FleetVpp>> burned;
    std::vector<const pg::pem::Coordinator*> coordinators;

    explicit WarmCoordinators(const pg::sim::Scenario& sc) {
        for (std::size_t i = 0; i < sc.vpps.size(); ++i) {
            if (sc.vpps[i].kind != pg::sim::VppKind::kFleet) continue;
            burned.push_back(std::make_unique<pg::pem::FleetVpp>(
                sc.vpps[i].vpp, pg::sim::vpp_seed(sc.seed, i), &pool));
            fmt::print(stderr, "vpp-server: burn-in of the coordinator of '{}'\n", sc.vpps[i].name);
            burned.back()->burn_in();
            coordinators.push_back(&burned.back()->coordinator());
        }
    }
};

}  // namespace

namespace {

// What vpp-server and aggregator share: the listening side, credentials, rates.
void add_server_options(CLI::App* s, NetArgs& a) {
    s->add_option("--address", a.address, "Address to bind (default 127.0.0.1)");
    s->add_option("--port", a.port, "TCP port (default 8750; 0 picks a free one)");
    s->add_option("--tls-cert", a.tls_cert, "PEM certificate chain: serve https and wss only");
    s->add_option("--tls-key", a.tls_key, "PEM private key of --tls-cert");
    s->add_flag("--allow-plaintext", a.allow_plaintext,
                "Serve plaintext on an address that is not loopback (credentials in the clear)");
    s->add_option("--db", a.db,
                  "Credential file of devices and principals (packetgrid devices|operators); "
                  "tokens may also come from PACKETGRID_{OPERATOR,VIEWER,GRID}_TOKEN");
    s->add_flag("--open-devices", a.open_devices,
                "Accept devices without credentials (loopback testing only)");
    s->add_option("--duration-s", a.duration_s, "Stop after this many seconds (default: Ctrl-C)");
    s->add_option("--set", a.overrides, "Override a scenario key: key=value (repeatable)");
    s->add_option("--max-rate", a.max_rate,
                  "Messages per second one connection may send (default 200000)");
    s->add_option("--max-device-rate", a.max_device_rate,
                  "Messages per second one device may send (default 100)");
    s->add_option("--report-deadline-s", a.report_deadline_s,
                  "Seconds a state (a shard's report at the aggregator) waits for missing "
                  "reports (default 10)");
    s->add_option("--web-root", a.web_root,
                  "Serve the dashboard's own files (GET /) from this folder instead of the ones "
                  "built in (developing the page; docs/dashboard.md)")
        ->check(CLI::ExistingDirectory);
    s->add_option("--nats", a.nats_url,
                  "Sharded VPP: the NATS server(s), nats://host:port[,nats://...], tls:// off "
                  "loopback; the broker user and password from PACKETGRID_NATS_USER and "
                  "PACKETGRID_NATS_PASSWORD (docs/scale-out.md)");
    s->add_option("--nats-ca", a.nats_ca, "With tls:// --nats: the CA of the broker's certificate")
        ->check(CLI::ExistingFile);
}

}  // namespace

void add_net_commands(CLI::App& app, NetArgs& a) {
    a.server_cmd = app.add_subcommand(
        "vpp-server", "Run the VPP as a live WebSocket server (devices at /ws/device)");
    auto* s = a.server_cmd;
    s->add_option("scenario", a.scenario,
                  "Scenario whose fleet VPPs are served (coordinator, period, packet)");
    add_server_options(s, a);
    s->add_option("--state", a.state,
                  "SQLite file of the durable state (registry, sequences, packet ledger)");
    add_speed_option(*s, a.speed, "Clock speed of the decision periods (default 1: real time)");
    s->add_flag("--lockstep", a.lockstep,
                "Decide each step's requests together when the grid's reference comes");
    s->add_option("--shard", a.shard,
                  "Serve shard I of N of a sharded VPP (I/N, lockstep; with --nats): the devices "
                  "enrolled in it, reporting each step to the aggregator");
    s->add_flag("--mqtt-devices", a.mqtt_devices,
                "A shard also takes devices over MQTT through the broker (topics "
                "pg/v1/<vpp>/dev/<shard>/<client>/up and /down; docs/scale-out.md)");

    a.aggregator_cmd = app.add_subcommand(
        "aggregator",
        "Combine a sharded VPP's shards (over NATS) into the VPP the grid side sees (/ws/grid)");
    auto* g = a.aggregator_cmd;
    g->add_option("scenario", a.scenario, "Scenario whose fleet VPPs are aggregated")->required();
    add_server_options(g, a);
    g->add_option("--shards", a.shards, "Number of shards of each VPP")->required();

    a.emulate_cmd = app.add_subcommand(
        "emulate", "Emulate a scenario's PEM fleet as devices connecting to a VPP server");
    auto* e = a.emulate_cmd;
    e->add_option("scenario", a.scenario, "Scenario whose fleet is emulated")->required();
    e->add_option("--vpp", a.vpp, "Fleet VPP of the scenario (default: the first)");
    e->add_option("--server", a.servers,
                  "The server: ws://host:port or wss://host:port (default ws://127.0.0.1:8750); "
                  "repeated, a sharded VPP's shards in shard order");
    e->add_option("--tls-ca", a.tls_ca, "wss: the CA certificate the server's must chain to");
    e->add_option("--transport", a.transport,
                  "ws: a WebSocket per connection (default); mqtt: MQTT 3.1.1 through the "
                  "broker to the shards (with --mqtt and --shards)")
        ->check(CLI::IsMember({"ws", "mqtt"}));
    e->add_option("--mqtt", a.mqtt, "The broker's MQTT listener, host:port (--transport mqtt)");
    e->add_option("--shards", a.shards, "The VPP's shard count (--transport mqtt)");
    e->add_option("--tokens", a.tokens,
                  "The devices' credentials: 'id token' lines (packetgrid devices add)");
    e->add_option("--connections", a.connections,
                  "Connections: 0 = one per device (single messages), K = K batched shards");
    e->add_option("--steps", a.steps, "Device steps to run (default: the scenario's duration)");
    auto* speed = add_speed_option(*e, a.speed, "Pace: a multiple of real time (default 1)");
    e->add_flag("--unpaced", a.unpaced, "Run each step as soon as the server has answered")
        ->excludes(speed);
    e->add_option("--set", a.overrides, "Override a scenario key: key=value (repeatable)");
    e->add_flag("--lockstep", a.lockstep, "Run each step when the server says so");
    e->add_flag("--quiet,-q", a.quiet, "No progress output");
}

namespace {

std::string env_or_empty(const char* name) {
    const char* v = std::getenv(name);
    return v != nullptr ? v : "";
}

// `--shard I/N`: the shard index and count, or a ConfigError naming what is wrong.
std::pair<int, int> parse_shard(const std::string& text) {
    int index = -1, count = 0;
    char slash = 0, extra = 0;
    const int n = std::sscanf(text.c_str(), "%d%c%d%c", &index, &slash, &count, &extra);
    if (n != 3 || slash != '/')
        throw pg::core::ConfigError(
            fmt::format("vpp-server: --shard '{}' is not I/N (for example 0/4)", text));
    if (count < 1 || count > 1024)
        throw pg::core::ConfigError(
            fmt::format("vpp-server: --shard '{}': the shard count must be in [1, 1024]", text));
    if (index < 0 || index >= count)
        throw pg::core::ConfigError(fmt::format(
            "vpp-server: --shard '{}': the shard index must be in [0, {}]", text, count - 1));
    return {index, count};
}

// One server process: a whole VPP server, a shard of it, or its aggregator.
int serve(const NetArgs& a, pg::net::HubRole role, int shard, int shards) {
    lift_open_file_limit();
    const char* name = role == pg::net::HubRole::kAggregator ? "aggregator" : "vpp-server";
    const bool lockstep = a.lockstep || role != pg::net::HubRole::kWhole;
    pg::net::VppServerOptions o;
    o.address = a.address;
    o.port = a.port;
    o.tls_cert = a.tls_cert;
    o.tls_key = a.tls_key;
    o.allow_plaintext = a.allow_plaintext;
    o.credential_file = a.db;
    o.credentials = pg::net::principals_from_environment();
    o.credentials.open_devices = a.open_devices;
    o.state_file = a.state;
    o.web_root = a.web_root;
    o.speed = a.speed;
    o.max_messages_per_s = a.max_rate;
    if (role != pg::net::HubRole::kWhole) {
        if (a.nats_url.empty())
            throw pg::core::ConfigError(fmt::format("{}: a sharded VPP needs --nats URL", name));
        if (!a.state.empty())
            throw pg::core::ConfigError(
                fmt::format("{}: --state is not for a sharded VPP (lockstep)", name));
        o.nats.url = a.nats_url;
        o.nats.tls_ca_file = a.nats_ca;
        o.nats.user = env_or_empty("PACKETGRID_NATS_USER");
        o.nats.password = env_or_empty("PACKETGRID_NATS_PASSWORD");
    }
    std::unique_ptr<WarmCoordinators> warm;
    if (!a.scenario.empty()) {
        const auto sc = pg::sim::load_scenario(a.scenario, a.overrides);
        o.vpps = pg::hil::hub_options(sc);
        // A shard's coordinator never decides: only the whole server and the aggregator
        // need the burn-in's.
        if (lockstep && role != pg::net::HubRole::kShard)
            warm = std::make_unique<WarmCoordinators>(sc);
    } else if (lockstep) {
        throw pg::core::ConfigError(fmt::format("{}: lockstep needs a scenario", name));
    }
    for (auto& h : o.vpps) {
        h.max_messages_per_device_s = a.max_device_rate;
        h.report_deadline_s = a.report_deadline_s;
    }
    o.role = role;
    o.lockstep = lockstep;
    o.shard = shard;
    o.shards = shards;
    if (a.mqtt_devices && role != pg::net::HubRole::kShard)
        throw pg::core::ConfigError(fmt::format("{}: --mqtt-devices is for a shard", name));
    o.devices_over_broker = a.mqtt_devices;
    o.check_command = [](const std::string& text, std::string* why) {
        pg::sim::OperatorCommand c;
        return pg::sim::parse_operator_command(text, &c, why);
    };
    pg::net::VppServer server(
        o, warm ? warm->coordinators : std::vector<const pg::pem::Coordinator*>{});
    server.start();
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    fmt::print(
        stderr, "{}: listening on {}://{}:{} ({}; operator: /api/state)\n", name,
        a.tls_cert.empty() ? "http" : "https", o.address, server.port(),
        role == pg::net::HubRole::kAggregator
            ? fmt::format("{} shards over {}; grid: /ws/grid", shards, a.nats_url)
        : role == pg::net::HubRole::kShard
            ? fmt::format("shard {}/{} over {}; devices: /ws/device", shard, shards, a.nats_url)
            : std::string("devices: /ws/device"));
    const auto start = std::chrono::steady_clock::now();
    while (!g_stop && server.failure().empty()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        if (a.duration_s > 0.0 &&
            std::chrono::steady_clock::now() - start > std::chrono::duration<double>(a.duration_s))
            break;
    }
    // A failure stopped the network thread's loop: the server is stopped (the thread joined)
    // before its state is read, which a stopped loop would never answer.
    const bool failed = !server.failure().empty();
    if (failed) server.stop();
    fmt::print("{}", server.state_json());
    std::fflush(stdout);  // before the reason of a failure, so that a log's tail ends with it
    if (!failed) server.stop();  // writes the state one last time, which may fail too
    // A server that stopped itself exits non-zero (1, an I/O failure), so that a supervisor
    // (hil, systemd) sees the failure instead of a server that lives on without serving.
    if (const std::string why = server.failure(); !why.empty())
        throw pg::core::IoError(fmt::format("{}: {}", name, why));
    return 0;
}

}  // namespace

int run_vpp_server(const NetArgs& a) {
    if (a.shard.empty()) {
        if (!a.nats_url.empty())
            throw pg::core::ConfigError("vpp-server: --nats is for a shard (--shard I/N)");
        return serve(a, pg::net::HubRole::kWhole, 0, 1);
    }
    if (!a.lockstep)
        throw pg::core::ConfigError(
            "vpp-server: a shard runs in lockstep only (give --lockstep; docs/scale-out.md)");
    const auto [index, count] = parse_shard(a.shard);
    return serve(a, pg::net::HubRole::kShard, index, count);
}

int run_aggregator(const NetArgs& a) {
    if (a.shards < 1 || a.shards > 1024)
        throw pg::core::ConfigError(
            fmt::format("aggregator: --shards {} is not in [1, 1024]", a.shards));
    return serve(a, pg::net::HubRole::kAggregator, 0, a.shards);
}

int run_emulate(const NetArgs& a) {
    const auto sc = pg::sim::load_scenario(a.scenario, a.overrides);
    const std::size_t index = pg::hil::fleet_vpp_index(sc, a.vpp);
    const auto& spec = sc.vpps[index];
    pg::core::ThreadPool pool(0);
    if (!a.quiet)
        fmt::print(stderr, "emulate: burn-in of '{}' ({} devices, {:.1f} h)\n", spec.name,
                   spec.vpp.fleet.device_count(), spec.vpp.fleet.burn_in_h);
    pg::net::EmulatorOptions o;
    o.lockstep = a.lockstep;
    // SIGTERM (packetgrid hil stopping a free-running emulator) ends the run with its report.
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    o.stop = &g_stop;
    if (a.lockstep) o.timeout_s = 120.0;  // the first go waits for the grid process to start
    o.server = pg::net::parse_endpoint(a.servers.empty() ? "ws://127.0.0.1:8750" : a.servers[0]);
    o.server.ca_file = a.tls_ca;
    if (a.transport == "mqtt") {
        const auto colon = a.mqtt.rfind(':');
        int port = 0;
        if (colon == std::string::npos ||
            std::sscanf(a.mqtt.c_str() + colon + 1, "%d", &port) != 1 || port < 1 || port > 65535)
            throw pg::core::ConfigError(fmt::format(
                "emulate: --mqtt '{}' is not host:port (the broker's MQTT listener)", a.mqtt));
        if (a.shards < 1) throw pg::core::ConfigError("emulate: --transport mqtt needs --shards N");
        o.transport = pg::net::EmulatorOptions::Transport::kMqtt;
        o.mqtt.host = a.mqtt.substr(0, colon);
        o.mqtt.port = static_cast<std::uint16_t>(port);
        o.shards = a.shards;
    }
    if (a.servers.size() > 1)
        for (const auto& url : a.servers) {
            o.shard_servers.push_back(pg::net::parse_endpoint(url));
            o.shard_servers.back().ca_file = a.tls_ca;
        }
    o.vpp = spec.name;
    if (!a.tokens.empty()) o.tokens = pg::net::read_token_file(a.tokens);
    o.connections = a.connections;
    o.speed = a.unpaced ? 0.0 : a.speed;
    o.steps = a.steps > 0 ? a.steps
                          : static_cast<std::int64_t>(sc.duration_s / spec.vpp.fleet.device_step_s);
    std::int64_t next_print = 1;
    const auto report = pg::net::run_emulator(
        spec.vpp, pg::sim::vpp_seed(sc.seed, index), &pool, o,
        [&](const pg::net::EmulatorReport& r) {
            if (a.quiet || r.steps < next_print) return;
            next_print = r.steps + std::max<std::int64_t>(1, o.steps / 10);
            fmt::print(stderr,
                       "emulate: step {}/{}: {} requests, {} grants, {} errors, {} reconnects\n",
                       r.steps, o.steps, r.requests, r.grants, r.errors, r.reconnects);
        });
    auto pct = [&](double q) { return pg::core::percentile(report.request_to_reply_ms, q); };
    fmt::print(
        "{{\"steps\": {}, \"requests\": {}, \"grants\": {}, \"denies\": {}, \"errors\": {}, "
        "\"reconnects\": {}, \"requests_while_down\": {}, \"request_to_reply_p50_ms\": {:.3f}, "
        "\"request_to_reply_p99_ms\": {:.3f}, \"wall_s\": {:.3f}}}\n",
        report.steps, report.requests, report.grants, report.denies, report.errors,
        report.reconnects, report.requests_while_down, pct(0.5), pct(0.99), report.wall_s);
    return 0;
}
