// SPDX-License-Identifier: MIT
// `packetgrid hil` and `packetgrid bridge`: the HIL layout on loopback (docs/protocol.md).
//
// hil starts the VPP server, the device emulator, the bridge and the grid process
// (`packetgrid run --vpp-server`) as child processes of this same executable, waits for
// each to be ready before starting the next, supervises them, and stops all of them on
// exit, on Ctrl-C or when one dies. The grid process writes the run's outputs; hil adds the
// network figures to its summary.json.
#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>

#include "cli_options.hpp"
#include "hil_broker.hpp"
#include "hil_figures.hpp"
#include "net_commands.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/thread_pool.hpp"
#include "packetgrid/hil/broker_config.hpp"
#include "packetgrid/hil/server_layout.hpp"
#include "packetgrid/net/bridge.hpp"
#include "packetgrid/net/credentials.hpp"
#include "packetgrid/net/emulator.hpp"
#include "packetgrid/net/loopback_ports.hpp"
#include "packetgrid/net/secret_file.hpp"
#include "packetgrid/net/ws_client.hpp"
#include "packetgrid/sim/engine.hpp"
#include "packetgrid/sim/scenario.hpp"
#include "supervisor.hpp"
#include "throwaway_tls.hpp"

namespace pg = packetgrid;
namespace fs = std::filesystem;

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) {
    g_stop = true;
}

// GET `target` of the server's operator API; null when it cannot be read (yet).
nlohmann::json server_get(const pg::net::Endpoint& server,
                          const std::string& target,
                          const std::string& token) {
    pg::net::HttpRequest r;
    r.host = server.host;
    r.port = server.port;
    r.tls = server.tls;
    r.ca_file = server.ca_file;
    r.target = target;
    r.bearer_token = token;
    try {
        const auto res = pg::net::http_request(r);
        if (res.status != 200) return {};
        return nlohmann::json::parse(res.body, nullptr, false);
    } catch (const pg::core::IoError&) {
        return {};
    }
}

// `--operator-token-file F`: the token in F, or a new one written to F (0600) when F does
// not exist yet, so that an operator's tools can read it while the run goes on. F is read
// as a secret file (this user's, 0600): a token file another user owns or can read was
// trusted once, the hostile probe's finding 16.
std::string operator_token_from(const fs::path& file, const char* flag) {
    std::error_code ec;
    if (fs::symlink_status(file, ec).type() != fs::file_type::not_found) {
        std::istringstream in(pg::net::read_secret_file(file, flag));
        std::string token;
        in >> token;
        if (token.empty())
            throw pg::core::ConfigError(file.string() + ": " + flag + " holds no token");
        return token;
    }
    const std::string token = pg::net::random_token();
    pg::net::write_secret_file(file, token + "\n", flag);
    return token;
}

std::string env_entry(pg::net::Role role, const std::string& token) {
    for (const auto& [r, name] : pg::net::kTokenVariables)
        if (r == role) return std::string(name) + "=" + token;
    return {};
}

}  // namespace

void add_hil_commands(CLI::App& app, HilArgs& a) {
    a.hil_cmd = app.add_subcommand(
        "hil", "Run a scenario in the HIL layout: VPP server, emulated devices, bridge, grid");
    auto* h = a.hil_cmd;
    h->add_option("scenario", a.scenario, "Scenario file (TOML)")->required();
    h->add_option("--out", a.out, "Output folder (as for run)")->required();
    h->add_flag("--lockstep", a.lockstep,
                "The grid advances a VPP period only when every device has answered it "
                "(outputs equal to `run`)");
    add_speed_option(*h, a.speed, "Without --lockstep: a multiple of real time (default 1)");
    h->add_option("--connections", a.connections,
                  "Emulator connections: K batched shards, or 0 for one per device");
    h->add_option("--latency-ms", a.latency_ms, "Bridge latency each way, ms");
    h->add_option("--quantum-mw", a.quantum_mw, "Bridge quantization of MW and MWh values");
    h->add_option("--server-port", a.server_port,
                  "The VPP server's port, for the operator API (default: a free one)");
    h->add_option("--operator-token-file", a.operator_token_file,
                  "The operator API's bearer token: read from this file, or a new one written "
                  "to it (0600) if it does not exist (default: in hil's private folder)");
    h->add_option("--viewer-token-file", a.viewer_token_file,
                  "A read-only viewer's token for the dashboard and the API: read from this "
                  "file, or a new one written to it (0600) if it does not exist (default: in "
                  "hil's private folder)");
    h->add_flag("--dashboard", a.dashboard,
                "Print the URL of the server's live dashboard and how to sign in to it "
                "(docs/dashboard.md)");
    h->add_flag("--tls", a.tls,
                "Serve https and wss with a certificate of a CA made for this run only");
    h->add_option("--state", a.state,
                  "The server's durable state (SQLite); a server that dies is started again "
                  "from it (paced runs)");
    h->add_option("--set", a.overrides, "Override a scenario key: key=value (repeatable)");
    h->add_option("--shards", a.shards,
                  "Shard the fleet VPP over N vpp-server shards and an aggregator, coordinated "
                  "over NATS (lockstep; docs/scale-out.md)");
    h->add_option("--nats", a.nats_url,
                  "With --shards: an existing NATS server or cluster (default: hil starts one)");
    h->add_option("--nats-cluster", a.nats_cluster,
                  "With --shards and no --nats: the NATS nodes hil starts (1 or 3)");
    h->add_option("--transport", a.transport,
                  "With --shards: the devices reach their shards over ws (WebSocket, default) "
                  "or mqtt (MQTT 3.1.1 through the NATS server's MQTT listener)")
        ->check(CLI::IsMember({"ws", "mqtt"}));
    h->add_flag("--quiet,-q", a.quiet, "No progress output");

    a.bridge_cmd = app.add_subcommand(
        "bridge", "Relay the grid process's /ws/grid to the VPP server (latency, quantization)");
    auto* b = a.bridge_cmd;
    b->add_option("--listen-port", a.listen_port, "Port the grid process connects to");
    b->add_option("--server", a.bridge_server, "The VPP server: ws://host:port or wss://...");
    b->add_option("--tls-ca", a.tls_ca, "wss: the CA certificate the server's must chain to");
    b->add_option("--latency-ms", a.latency_ms, "Added latency each way, ms");
    b->add_option("--quantum-mw", a.quantum_mw, "Quantum of MW and MWh values, 0 for none");
}

int run_bridge_command(const HilArgs& a) {
    pg::net::BridgeOptions o;
    o.listen_port = a.listen_port;
    o.server = pg::net::parse_endpoint(a.bridge_server);
    o.server.ca_file = a.tls_ca;
    o.latency_ms = a.latency_ms;
    o.quantum_mw = a.quantum_mw;
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    const auto c = pg::net::run_bridge(o, g_stop, [](std::uint16_t port) {
        fmt::print(stderr, "bridge: listening on 127.0.0.1:{}\n", port);
    });
    fmt::print(
        "{{\"connections\": {}, \"to_grid\": {}, \"to_server\": {}, \"failures\": {}, "
        "\"reconnects\": {}}}\n",
        c.connections, c.to_grid, c.to_server, c.failures, c.reconnects);
    return 0;
}

namespace {

// One HIL run: the four processes, started in order, each once the one before is ready.
// Everything secret lives in a private folder (0700) and reaches a child through its
// environment or a 0600 file, never its command line.
class HilRun {
  public:
    explicit HilRun(const HilArgs& a);
    ~HilRun();

    void start_broker();
    void start_server();
    void start_shards();
    void start_emulator();
    void start_bridge();
    /// Runs the grid process to its end; 130 if interrupted, 0 when it succeeded.
    int run_grid();
    /// The network figures, from the server's counters, into the run's summary.json.
    void add_network_figures();

  private:
    void say(const std::string& s) const {
        if (!a_.quiet) fmt::print(stderr, "[hil] {}\n", s);
    }
    std::vector<std::string> with_sets(std::vector<std::string> v) const {
        for (const auto& s : a_.overrides) v.insert(v.end(), {"--set", s});
        return v;
    }
    [[noreturn]] void fail(const std::string& why, const Child& c) {
        const std::string log = sup_.log_of(c);
        sup_.stop_all();
        keep_logs_ = true;
        throw pg::core::IoError(fmt::format("hil: {}:\n{}\n(logs in {})", why, log, dir_.string()));
    }
    void make_credentials();
    nlohmann::json state() const { return server_get(server_, "/api/state", operator_token_); }
    nlohmann::json shard_state(std::size_t i) const {
        return server_get(shards_[i], "/api/state", operator_token_);
    }
    std::int64_t devices_online() const;
    std::vector<std::string> server_flags() const;
    void wait_server_ready(double timeout_s);
    void restart_server(const Child& died);
    bool is_nats_node(const Child& c) const { return c.name.starts_with("nats-"); }
    std::vector<std::string> broker_env(std::size_t user) const;
    static void append(std::vector<std::string>& v, const std::vector<std::string>& more) {
        v.insert(v.end(), more.begin(), more.end());
    }
    // A shard that died, started again (a few times at most: one that cannot start fails
    // the run). Meanwhile the aggregator closes each step without it at the deadline (its
    // last report standing in, its requests denied); back, it takes up the step its
    // devices report when they reconnect (docs/scale-out.md).
    bool restart_shard(Child& died) {
        if (!died.name.starts_with("shard-") || died.starts > kShardStarts) return false;
        ++shard_restarts_;
        say(fmt::format("{}; its devices' requests are denied until it is back; started again",
                        describe(died)));
        sup_.restart(died);
        const std::size_t i = std::stoul(died.name.substr(6));
        wait_ready(sup_, g_stop, died.name, 300.0,
                   [&] { return !server_get(shards_[i], "/healthz", "").is_null(); });
        say(fmt::format("{} (pid {}) restarted", died.name, died.pid));
        return true;
    }
    static constexpr int kShardStarts = 5;
    // One node of a cluster died: the clients fail over to the others meanwhile; the node
    // is started again so that the cluster keeps three.
    void restart_nats_node(Child& died) {
        ++nats_restarts_;
        say(fmt::format("{}; the clients fail over to the other nodes; started again",
                        describe(died)));
        sup_.restart(died);
    }

    const HilArgs& a_;
    pg::sim::Scenario sc_;
    const pg::sim::VppSpec& fleet_;
    std::string self_;
    fs::path dir_;  // private: logs, credentials, certificates
    bool keep_logs_ = false;
    Supervisor sup_;
    pg::net::Endpoint server_;
    std::uint16_t bridge_port_ = 0;
    std::string operator_token_, viewer_token_, grid_token_;
    fs::path operator_token_file_, viewer_token_file_, credential_file_, device_tokens_;
    std::optional<ThrowawayTls> tls_;
    std::int64_t periods_ = 0, devices_ = 0;
    Child* server_child_ = nullptr;
    Child* emulator_ = nullptr;
    int server_restarts_ = 0;
    // Scale-out: the shards' endpoints (server_ is then the aggregator) and the broker.
    std::vector<pg::net::Endpoint> shards_;
    std::string nats_url_;
    int nats_restarts_ = 0, shard_restarts_ = 0;
    std::uint16_t mqtt_port_ = 0;  // the NATS node's MQTT listener (--transport mqtt)
    std::vector<std::pair<std::uint32_t, std::string>> mqtt_device_tokens_;
    std::vector<pg::hil::BrokerUser> broker_users_;  // aggregator, shard 0..N-1, devices
    std::chrono::steady_clock::time_point wall0_ = std::chrono::steady_clock::now();
};

HilRun::HilRun(const HilArgs& a)
    : a_(a),
      sc_(pg::sim::load_scenario(a.scenario, a.overrides)),
      fleet_(sc_.vpps[pg::hil::fleet_vpp_index(sc_, "")]),
      self_(fs::read_symlink("/proc/self/exe").string()),
      dir_(make_private_dir("packetgrid-hil")),
      sup_(dir_) {
    if (a.connections < 0)
        throw pg::core::ConfigError("--connections must be 0 (one per device) or more");
    // A lockstep run is a reproduction of `run`, replayable from its start; a server
    // restarted mid-step cannot rejoin it.
    if (a.lockstep && !a.state.empty())
        throw pg::core::ConfigError("hil: --state is for paced runs, not --lockstep");
    if (a.shards < 0 || a.shards > 64)
        throw pg::core::ConfigError(fmt::format("hil: --shards {} is not in [0, 64]", a.shards));
    if (a.shards > 0 && !a.lockstep)
        throw pg::core::ConfigError("hil: --shards runs in lockstep only (give --lockstep)");
    if (a.nats_cluster != 1 && a.nats_cluster != 3)
        throw pg::core::ConfigError(
            fmt::format("hil: --nats-cluster {} is not 1 or 3", a.nats_cluster));
    if (a.shards == 0 && (!a.nats_url.empty() || a.nats_cluster != 1 || a.transport != "ws"))
        throw pg::core::ConfigError(
            "hil: --nats, --nats-cluster and --transport are for --shards N");
    // NATS's MQTT listener needs JetStream, which a cluster configures per node in files.
    if (a.transport == "mqtt" && (a.nats_cluster != 1 || !a.nats_url.empty()))
        throw pg::core::ConfigError(
            "hil: --transport mqtt runs its own single NATS node (no --nats, --nats-cluster 1)");
    server_.port = a.server_port > 0 ? a.server_port : pg::net::free_loopback_port();
    bridge_port_ = pg::net::free_loopback_port();
    periods_ = std::llround(sc_.duration_s / fleet_.vpp.fleet.device_step_s);
    devices_ = fleet_.vpp.fleet.device_count();
    operator_token_file_ =
        a.operator_token_file.empty() ? dir_ / "operator.token" : fs::path(a.operator_token_file);
    operator_token_ = operator_token_from(operator_token_file_, "--operator-token-file");
    viewer_token_file_ =
        a.viewer_token_file.empty() ? dir_ / "viewer.token" : fs::path(a.viewer_token_file);
    viewer_token_ = operator_token_from(viewer_token_file_, "--viewer-token-file");
    if (viewer_token_ == operator_token_)
        throw pg::core::ConfigError("hil: the viewer's token file holds the operator's token");
    grid_token_ = pg::net::random_token();
    make_credentials();
    if (a.tls) {
        tls_ = make_throwaway_tls(sup_, dir_);
        server_.tls = true;
        server_.ca_file = tls_->ca_cert;
    }
    for (int i = 0; i < a.shards; ++i) {
        pg::net::Endpoint e = server_;
        e.port = pg::net::free_loopback_port();
        shards_.push_back(e);
    }
}

HilRun::~HilRun() {
    sup_.stop_all();
    std::error_code ec;
    if (!keep_logs_) fs::remove_all(dir_, ec);
}

// Every emulated device its own credential, in the server's credential file and in the
// emulator's token file (both 0600 in the private folder).
void HilRun::make_credentials() {
    credential_file_ = dir_ / "credentials.db";
    device_tokens_ = dir_ / "device.tokens";
    pg::net::CredentialStore store(credential_file_);
    // Each enrolled as what it is, so that a hello claiming more is refused.
    pg::core::ThreadPool pool(0);
    const auto enrolled = pg::net::fleet_enrollments(
        fleet_.vpp, pg::sim::vpp_seed(sc_.seed, pg::hil::fleet_vpp_index(sc_, "")), &pool);
    const auto tokens = store.add_devices(
        fleet_.name, 0, static_cast<std::uint32_t>(std::max<std::int64_t>(devices_ - 1, 0)),
        [&](std::uint32_t d) { return std::optional(enrolled.at(d)); });
    pg::net::write_token_file(device_tokens_, tokens);
    // Over MQTT the broker checks each device's credential too (docs/security.md).
    if (a_.transport == "mqtt") mqtt_device_tokens_ = tokens;
}

// Ready, not only alive: serving, and its state writable.
void HilRun::wait_server_ready(double timeout_s) {
    wait_ready(sup_, g_stop, "the VPP server", timeout_s,
               [&] { return !server_get(server_, "/readyz", "").is_null(); });
}

// Every server's flags: its credentials, TLS, and no rate limit to speak of (hil's devices
// are its own emulator, whose connections carry whole fleets).
std::vector<std::string> HilRun::server_flags() const {
    std::vector<std::string> args = {"--db", credential_file_.string(), "--max-rate",
                                     "1e9",  "--max-device-rate",       "1e9"};
    if (tls_)
        args.insert(args.end(), {"--tls-cert", tls_->server_cert.string(), "--tls-key",
                                 tls_->server_key.string()});
    return args;
}

std::string nats_server_binary() {
    for (const char* p : {"/usr/sbin/nats-server", "/usr/bin/nats-server"})
        if (fs::exists(p)) return p;
    throw pg::core::ConfigError(
        "hil: --shards needs nats-server (Debian package nats-server; tools/install-deps.sh)");
}

// A NATS server, or a cluster of three on loopback, each node its own process, with a user
// per process and per MQTT device, each allowed its own subjects only (hil_broker.hpp).
void HilRun::start_broker() {
    pg::hil::BrokerUsersSpec spec;
    for (const auto& h : pg::hil::hub_options(sc_)) spec.vpps.push_back(h.vpp);
    spec.shards = a_.shards;
    spec.mqtt_devices = mqtt_device_tokens_;
    broker_users_ = pg::hil::sharded_vpp_users(spec);
    if (!a_.nats_url.empty()) {
        // A deployment's broker: its users are the deployment's, from this environment.
        nats_url_ = a_.nats_url;
        broker_users_.clear();
        return;
    }
    const LocalBroker b = plan_local_broker(
        dir_, nats_server_binary(), {a_.nats_cluster, a_.transport == "mqtt", broker_users_});
    for (std::size_t i = 0; i < b.node_commands.size(); ++i)
        sup_.start(fmt::format("nats-{}", i), b.node_commands[i]);
    nats_url_ = b.url;
    mqtt_port_ = b.mqtt_port;
    for (const std::uint16_t port : b.client_ports)
        wait_ready(sup_, g_stop, "the NATS server", 30.0, [&] {
            return pg::net::loopback_port_accepts(port) &&
                   (mqtt_port_ == 0 || pg::net::loopback_port_accepts(mqtt_port_));
        });
    say(fmt::format("nats-server: {} node(s) at {}{}, {} users", b.client_ports.size(), nats_url_,
                    mqtt_port_ ? fmt::format(", MQTT on 127.0.0.1:{}", mqtt_port_) : "",
                    broker_users_.size()));
}

// The broker identity of the aggregator (0) or shard i (1 + i); none with a deployment's
// broker, whose processes take theirs from hil's environment.
std::vector<std::string> HilRun::broker_env(std::size_t user) const {
    return user < broker_users_.size() ? broker_identity_env(broker_users_[user])
                                       : std::vector<std::string>{};
}

void HilRun::start_server() {
    const bool sharded = !shards_.empty();
    std::vector<std::string> args = {self_, sharded ? "aggregator" : "vpp-server", a_.scenario,
                                     "--port", std::to_string(server_.port)};
    const auto flags = server_flags();
    args.insert(args.end(), flags.begin(), flags.end());
    if (sharded)
        args.insert(args.end(), {"--shards", std::to_string(shards_.size()), "--nats", nats_url_});
    else if (a_.lockstep)
        args.push_back("--lockstep");
    else
        args.insert(args.end(), {"--speed", fmt::format("{}", a_.speed)});
    if (!a_.state.empty()) args.insert(args.end(), {"--state", a_.state});
    std::vector<std::string> env = {env_entry(pg::net::Role::kOperator, operator_token_),
                                    env_entry(pg::net::Role::kViewer, viewer_token_),
                                    env_entry(pg::net::Role::kGrid, grid_token_)};
    if (sharded) append(env, broker_env(0));
    server_child_ = &sup_.start(sharded ? "aggregator" : "vpp-server", with_sets(args), env);
    say(fmt::format("{} (pid {}) on {} ({}); operator token in {}",
                    sharded ? "aggregator" : "vpp-server", server_child_->pid, server_.url("http"),
                    a_.lockstep ? "lockstep" : fmt::format("speed {}", a_.speed),
                    operator_token_file_.string()));
    wait_server_ready(300.0);
    // Printed with --quiet too: the URL is what the flag is for.
    if (a_.dashboard)
        fmt::print(stderr,
                   "[hil] dashboard: open {}/ and sign in with the operator's token (in {}) or a "
                   "viewer's, read-only (in {}); the page is live while the run goes on\n",
                   server_.url("http"), operator_token_file_.string(), viewer_token_file_.string());
}

void HilRun::start_shards() {
    for (std::size_t i = 0; i < shards_.size(); ++i) {
        std::vector<std::string> args = {self_,       "vpp-server",
                                         a_.scenario, "--lockstep",
                                         "--shard",   fmt::format("{}/{}", i, shards_.size()),
                                         "--nats",    nats_url_,
                                         "--port",    std::to_string(shards_[i].port)};
        const auto flags = server_flags();
        args.insert(args.end(), flags.begin(), flags.end());
        if (mqtt_port_) args.push_back("--mqtt-devices");
        std::vector<std::string> env = {env_entry(pg::net::Role::kOperator, operator_token_)};
        append(env, broker_env(1 + i));
        const Child& c = sup_.start(fmt::format("shard-{}", i), with_sets(args), env);
        say(fmt::format("shard {}/{} (pid {}) on {}", i, shards_.size(), c.pid,
                        shards_[i].url("http")));
    }
    for (std::size_t i = 0; i < shards_.size(); ++i)
        wait_ready(sup_, g_stop, fmt::format("shard {}", i), 300.0,
                   [&] { return !server_get(shards_[i], "/healthz", "").is_null(); });
}

std::int64_t HilRun::devices_online() const {
    std::int64_t n = 0;
    for (std::size_t i = 0; i < std::max<std::size_t>(shards_.size(), 1); ++i) {
        const auto j = shards_.empty() ? state() : shard_state(i);
        if (!j.is_object()) return -1;
        n += j["vpp"][fleet_.name]["devices_online"].get<std::int64_t>();
    }
    return n;
}

// The server (from its --state file) or the aggregator (which holds no state: it takes up
// the step the shards hold undecided, docs/scale-out.md) started again.
void HilRun::restart_server(const Child& died) {
    // A server started without its file starts afresh: its devices' grants and marks gone.
    if (!a_.state.empty() && !fs::exists(a_.state))
        fail(describe(died) + " and its state file " + a_.state + " is gone", died);
    ++server_restarts_;
    say(fmt::format("{}; started again{} (restart {})", describe(died),
                    a_.state.empty() ? "" : " from " + a_.state, server_restarts_));
    sup_.restart(*server_child_);
    say(fmt::format("{} (pid {}) restarted", server_child_->name, server_child_->pid));
    wait_server_ready(300.0);
}

void HilRun::start_emulator() {
    std::vector<std::string> args = {self_, "emulate", a_.scenario};
    if (mqtt_port_ != 0)
        // Finding of a hostile probe: the emulator was given the shards' WebSockets only, so
        // `--transport mqtt` never carried a device over MQTT.
        args.insert(args.end(),
                    {"--transport", "mqtt", "--mqtt", fmt::format("127.0.0.1:{}", mqtt_port_),
                     "--shards", std::to_string(shards_.size())});
    else if (shards_.empty())
        args.insert(args.end(), {"--server", server_.url("ws")});
    else
        for (const auto& e : shards_) args.insert(args.end(), {"--server", e.url("ws")});
    args.insert(args.end(), {"--tokens", device_tokens_.string(), "--vpp", fleet_.name,
                             "--connections", std::to_string(a_.connections), "-q"});
    if (tls_) args.insert(args.end(), {"--tls-ca", tls_->ca_cert.string()});
    if (a_.lockstep) {
        args.insert(args.end(), {"--lockstep", "--steps", std::to_string(periods_)});
    } else {
        // It runs past the grid's end and is stopped with the rest.
        args.insert(args.end(), {"--speed", fmt::format("{}", a_.speed), "--steps",
                                 std::to_string(periods_ + periods_ / 10 + 60)});
    }
    emulator_ = &sup_.start("emulate", with_sets(args));
    say(a_.connections == 0 ? fmt::format("emulator: {} devices, one connection each", devices_)
                            : fmt::format("emulator: {} devices over {} connections{}", devices_,
                                          a_.connections, shards_.empty() ? "" : " per shard"));
    wait_ready(sup_, g_stop, "the devices", 600.0, [&] { return devices_online() == devices_; });
}

void HilRun::start_bridge() {
    std::vector<std::string> args = {self_,           "bridge",
                                     "--listen-port", std::to_string(bridge_port_),
                                     "--server",      server_.url("ws"),
                                     "--latency-ms",  fmt::format("{}", a_.latency_ms),
                                     "--quantum-mw",  fmt::format("{}", a_.quantum_mw)};
    if (tls_) args.insert(args.end(), {"--tls-ca", tls_->ca_cert.string()});
    sup_.start("bridge", args);
    wait_ready(sup_, g_stop, "the bridge", 30.0,
               [&] { return pg::net::loopback_port_accepts(bridge_port_); });
    say(fmt::format("bridge on 127.0.0.1:{} (latency {} ms, quantum {} MW)", bridge_port_,
                    a_.latency_ms, a_.quantum_mw));
}

int HilRun::run_grid() {
    // The grid process speaks plaintext to the bridge on loopback, as a simulator speaks to
    // the microcontroller beside it; the bridge's link to the server is the one over TLS.
    std::vector<std::string> args = {self_,
                                     "run",
                                     a_.scenario,
                                     "--out",
                                     a_.out,
                                     "--vpp-server",
                                     fmt::format("ws://127.0.0.1:{}", bridge_port_),
                                     "-q"};
    if (!a_.lockstep) args.insert(args.end(), {"--speed", fmt::format("{}", a_.speed)});
    Child& grid =
        sup_.start("grid", with_sets(args), {env_entry(pg::net::Role::kGrid, grid_token_)});
    say("grid process running");
    while (grid.running) {
        if (g_stop) {
            sup_.stop_all();
            fmt::print(stderr, "hil: interrupted; every child stopped\n");
            return 130;
        }
        Child* c = sup_.poll();
        // The aggregator holds no state: started again whatever ended it. A server with
        // --state is started again after a crash; one that exited on its own (its state
        // cannot be written) would meet the same again: the run stops with its reason.
        if (c && c == server_child_ && (!shards_.empty() || (!a_.state.empty() && crashed(*c))))
            restart_server(*c);
        else if (c && is_nats_node(*c) && a_.nats_cluster > 1)
            restart_nats_node(*c);
        else if (c && restart_shard(*c))
            continue;
        else if (c && c != &grid && !(c == emulator_ && c->status == 0 && a_.lockstep))
            fail(describe(*c) + " during the run", *c);
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (!WIFEXITED(grid.status) || WEXITSTATUS(grid.status) != 0) fail(describe(grid), grid);
    return 0;
}

void HilRun::add_network_figures() {
    const auto aggregator = state();
    std::vector<nlohmann::json> shard_states;
    for (std::size_t i = 0; i < shards_.size(); ++i) shard_states.push_back(shard_state(i));
    const auto st = shards_.empty() ? aggregator : combined_shard_state(shard_states, fleet_.name);
    sup_.stop(*emulator_);  // a free-running emulator reports on SIGTERM; lockstep's has ended
    const nlohmann::json emu = last_json_line(dir_ / "emulate.log");
    sup_.stop_all();
    const fs::path summary_path = fs::path(a_.out) / "summary.json";
    std::ifstream in(summary_path);
    auto summary = nlohmann::ordered_json::parse(in, nullptr, false);
    in.close();
    if (summary.is_discarded() || !st.is_object())
        throw pg::core::IoError("hil: the run's summary.json or the server's state is unreadable");
    nlohmann::ordered_json net;
    net["mode"] = a_.lockstep ? "lockstep" : "speed";
    if (!a_.lockstep) net["speed"] = a_.speed;
    net["tls"] = a_.tls;
    net["devices"] = devices_;
    net["connections"] = a_.connections;
    net["bridge_latency_ms"] = a_.latency_ms;
    net["bridge_quantum_mw"] = a_.quantum_mw;
    net.update(network_section(st, fleet_.name));
    if (!shards_.empty() && aggregator.is_object()) {
        const auto& k = aggregator["vpp"][fleet_.name]["counters"];
        net["shards"] = shards_.size();
        net["nats_nodes"] = a_.nats_url.empty() ? a_.nats_cluster : 0;
        net["nats_restarts"] = nats_restarts_;
        net["shard_restarts"] = shard_restarts_;
        net["aggregator_restarts"] = server_restarts_;
        net["transport"] = a_.transport;
        // The device links the shards served through the broker: what shows that devices
        // spoke MQTT (0 over WebSockets).
        std::int64_t links = 0;
        for (const auto& j : shard_states)
            if (j.is_object()) links += j["server"]["broker_device_links"].get<std::int64_t>();
        net["device_links_over_broker"] = links;
        net["aggregator"] = {{"requests_decided", k["requests_decided"]},
                             {"grants", k["grants"]},
                             {"cutoff_queries", k["cutoff_queries"]},
                             {"step_completion_p50_ms", k["step_completion_p50_ms"]},
                             {"step_completion_p99_ms", k["step_completion_p99_ms"]},
                             {"steps_shards_absent", k["steps_shards_absent"]},
                             {"broker_duplicates", k["broker_duplicates"]},
                             {"broker_late", k["broker_late"]},
                             {"broker_refused", k["broker_refused"]},
                             {"broker", aggregator["broker"]}};
    }
    if (!a_.state.empty())
        net["recovery"] = {{"server_restarts", server_restarts_},
                           {"downtime_s", st["recovery"]["downtime_s"]},
                           {"recovered_packets", st["recovery"]["recovered_packets"]}};
    // Round trips as the devices see them: from sending the frame that carries a request
    // to reading its grant or deny (lockstep: the wait for the grid's step included).
    if (emu.is_object() && emu.contains("reconnects")) {
        // The emulator's links opened again after their server went, and the requests
        // its devices made meanwhile (denied, as the devices see them).
        net["device_reconnects"] = emu["reconnects"];
        net["requests_while_down"] = emu["requests_while_down"];
    }
    if (emu.is_object() && emu.contains("request_to_reply_p50_ms")) {
        net["request_to_grant_p50_ms"] = emu["request_to_reply_p50_ms"];
        net["request_to_grant_p99_ms"] = emu["request_to_reply_p99_ms"];
    }
    // At the server, in lockstep: from a request's arrival to its step's decision (online,
    // a request is decided as it is read).
    if (a_.lockstep) {
        const auto& k = st["vpp"][fleet_.name]["counters"];
        net["server_decision_p50_ms"] = k["request_to_decision_p50_ms"];
        net["server_decision_p99_ms"] = k["request_to_decision_p99_ms"];
    }
    net["wall_s"] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0_).count();
    summary["net"] = net;
    if (a_.lockstep) summary["realtime"] = {{"mode", "lockstep (not paced)"}};
    const fs::path tmp = summary_path.string() + ".hil-tmp";
    {
        std::ofstream out(tmp);
        out << summary.dump(2) << "\n";
        if (!out) throw pg::core::IoError("hil: cannot write " + tmp.string());
    }
    fs::rename(tmp, summary_path);
    say(fmt::format("done in {:.1f} s: {} requests over the network; outputs in {}",
                    net["wall_s"].get<double>(), net["requests"].get<std::int64_t>(), a_.out));
}

}  // namespace

int run_hil(const HilArgs& a) {
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    HilRun run(a);
    if (a.shards > 0) run.start_broker();
    run.start_server();
    if (a.shards > 0) run.start_shards();
    run.start_emulator();
    run.start_bridge();
    if (const int rc = run.run_grid(); rc != 0) return rc;
    run.add_network_figures();
    return 0;
}
