// SPDX-License-Identifier: MIT
// `packetgrid hil` and `packetgrid bridge`: the HIL layout on loopback (docs/protocol.md).
//
// hil starts the VPP server, the device emulator, the bridge and the grid process
// (`packetgrid run --vpp-server`) as child processes of this same executable, waits for
// each to be ready before starting the next, supervises them, and stops all of them on
// exit, on Ctrl-C or when one dies. The grid process writes the run's outputs; hil adds the
// network figures to its summary.json.
#include <fmt/format.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <deque>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "cli_options.hpp"
#include "net_commands.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/bridge.hpp"
#include "packetgrid/net/layout.hpp"
#include "packetgrid/net/ws_client.hpp"
#include "packetgrid/sim/scenario.hpp"

namespace pg = packetgrid;
namespace fs = std::filesystem;

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) {
    g_stop = true;
}

// A free loopback port (bound and released: a small race, acceptable on loopback).
std::uint16_t free_port() {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof a;
    if (fd < 0 || bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
        getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0)
        throw pg::core::IoError("hil: no free loopback port");
    close(fd);
    return ntohs(a.sin_port);
}

bool port_open(std::uint16_t port) {
    const int fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(port);
    const bool ok = fd >= 0 && connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    if (fd >= 0) close(fd);
    return ok;
}

struct Child {
    std::string name;
    pid_t pid = -1;
    int status = 0;
    bool running = false;
};

class Supervisor {
  public:
    explicit Supervisor(fs::path logs) : logs_(std::move(logs)) {}
    ~Supervisor() { stop_all(); }

    Child& start(const std::string& name, const std::vector<std::string>& args) {
        const fs::path log = logs_ / (name + ".log");
        const pid_t pid = fork();
        if (pid < 0) throw pg::core::IoError("hil: fork failed");
        if (pid == 0) {
            // The child dies with hil, whatever kills hil.
            prctl(PR_SET_PDEATHSIG, SIGTERM);
            std::FILE* f = std::fopen(log.c_str(), "w");
            if (f) {
                dup2(fileno(f), STDOUT_FILENO);
                dup2(fileno(f), STDERR_FILENO);
            }
            std::vector<char*> argv;
            for (const auto& s : args) argv.push_back(const_cast<char*>(s.c_str()));
            argv.push_back(nullptr);
            execv(argv[0], argv.data());
            _exit(127);
        }
        children_.push_back({name, pid, 0, true});
        return children_.back();
    }
    // Reaps exited children; returns the first one that exited, if any.
    Child* poll() {
        for (auto& c : children_) {
            if (!c.running) continue;
            if (waitpid(c.pid, &c.status, WNOHANG) == c.pid) {
                c.running = false;
                return &c;
            }
        }
        return nullptr;
    }
    bool wait_for(Child& c, double timeout_s) {
        const auto end =
            std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
        while (c.running && std::chrono::steady_clock::now() < end) {
            poll();
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
        }
        return !c.running;
    }
    void stop(Child& c) {
        if (!c.running) return;
        kill(c.pid, SIGTERM);
        if (!wait_for(c, 5.0)) {
            kill(c.pid, SIGKILL);
            waitpid(c.pid, &c.status, 0);
            c.running = false;
        }
    }
    void stop_all() {
        for (auto it = children_.rbegin(); it != children_.rend(); ++it) stop(*it);
    }
    std::string log_of(const Child& c) const {
        std::ifstream in(logs_ / (c.name + ".log"));
        std::string text((std::istreambuf_iterator<char>(in)), {});
        return text.size() > 2000 ? text.substr(text.size() - 2000) : text;
    }

  private:
    fs::path logs_;
    std::deque<Child> children_;
};

std::string describe(const Child& c) {
    if (WIFEXITED(c.status))
        return fmt::format("{} exited with status {}", c.name, WEXITSTATUS(c.status));
    if (WIFSIGNALED(c.status))
        return fmt::format("{} was killed by signal {}", c.name, WTERMSIG(c.status));
    return c.name + " stopped";
}

// Waits until `ready()` while every child runs; throws naming the child that died.
template <typename F>
void wait_ready(Supervisor& sup, const char* what, double timeout_s, F ready) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (!ready()) {
        if (g_stop) throw pg::core::Error("hil: interrupted");
        if (Child* c = sup.poll())
            throw pg::core::IoError(fmt::format("hil: {} while waiting for {}:\n{}", describe(*c),
                                                what, sup.log_of(*c)));
        if (std::chrono::steady_clock::now() > end)
            throw pg::core::IoError(fmt::format("hil: {} not ready within {} s", what, timeout_s));
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
}

nlohmann::json server_state(std::uint16_t port) {
    pg::net::HttpRequest r;
    r.port = port;
    try {
        const auto res = pg::net::http_request(r);
        if (res.status != 200) return {};
        return nlohmann::json::parse(res.body, nullptr, false);
    } catch (const pg::core::IoError&) {
        return {};
    }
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
    h->add_option("--operator-token", a.operator_token,
                  "The operator API's bearer token (default: a random one)");
    h->add_option("--set", a.overrides, "Override a scenario key: key=value (repeatable)");
    h->add_flag("--quiet,-q", a.quiet, "No progress output");

    a.bridge_cmd = app.add_subcommand(
        "bridge", "Relay the grid process's /ws/grid to the VPP server (latency, quantization)");
    auto* b = a.bridge_cmd;
    b->add_option("--listen-port", a.listen_port, "Port the grid process connects to");
    b->add_option("--server-port", a.bridge_server_port, "The VPP server's port");
    b->add_option("--latency-ms", a.latency_ms, "Added latency each way, ms");
    b->add_option("--quantum-mw", a.quantum_mw, "Quantum of MW and MWh values, 0 for none");
}

int run_bridge_command(const HilArgs& a) {
    pg::net::BridgeOptions o;
    o.listen_port = a.listen_port;
    o.server_port = a.bridge_server_port;
    o.latency_ms = a.latency_ms;
    o.quantum_mw = a.quantum_mw;
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    const auto c = pg::net::run_bridge(o, g_stop, [](std::uint16_t port) {
        fmt::print(stderr, "bridge: listening on 127.0.0.1:{}\n", port);
    });
    fmt::print("{{\"connections\": {}, \"to_grid\": {}, \"to_server\": {}, \"failures\": {}}}\n",
               c.connections, c.to_grid, c.to_server, c.failures);
    return 0;
}

namespace {

// One HIL run: the four processes, started in order, each once the one before is ready.
class HilRun {
  public:
    explicit HilRun(const HilArgs& a)
        : a_(a),
          sc_(pg::sim::load_scenario(a.scenario, a.overrides)),
          fleet_(sc_.vpps[pg::net::fleet_vpp_index(sc_, "")]),
          self_(fs::read_symlink("/proc/self/exe").string()),
          logs_(fs::temp_directory_path() / fmt::format("packetgrid-hil-{}", getpid())),
          sup_(logs_) {
        if (a.connections < 0)
            throw pg::core::ConfigError("--connections must be 0 (one per device) or more");
        fs::create_directories(logs_);
        server_port_ = a.server_port > 0 ? a.server_port : free_port();
        bridge_port_ = free_port();
        token_ = !a.operator_token.empty()
                     ? a.operator_token
                     : fmt::format("{:016x}", std::random_device{}() * 0x9e3779b97f4a7c15ull);
        periods_ = std::llround(sc_.duration_s / fleet_.vpp.fleet.device_step_s);
        devices_ = fleet_.vpp.fleet.device_count();
    }

    void start_server();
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
        throw pg::core::IoError(
            fmt::format("hil: {}:\n{}\n(logs in {})", why, log, logs_.string()));
    }

    const HilArgs& a_;
    pg::sim::Scenario sc_;
    const pg::sim::VppSpec& fleet_;
    std::string self_;
    fs::path logs_;
    Supervisor sup_;
    std::uint16_t server_port_ = 0, bridge_port_ = 0;
    std::string token_;
    std::int64_t periods_ = 0, devices_ = 0;
    Child* emulator_ = nullptr;
    std::chrono::steady_clock::time_point wall0_ = std::chrono::steady_clock::now();
};

void HilRun::start_server() {
    // Our own emulator's shards carry whole fleets: no per-connection rate limit to speak of.
    std::vector<std::string> args = {self_,
                                     "vpp-server",
                                     a_.scenario,
                                     "--port",
                                     std::to_string(server_port_),
                                     "--operator-token",
                                     token_,
                                     "--max-rate",
                                     "1e9"};
    if (a_.lockstep)
        args.push_back("--lockstep");
    else
        args.insert(args.end(), {"--speed", fmt::format("{}", a_.speed)});
    sup_.start("vpp-server", with_sets(args));
    say(fmt::format("vpp-server on 127.0.0.1:{} ({})", server_port_,
                    a_.lockstep ? "lockstep" : fmt::format("speed {}", a_.speed)));
    wait_ready(sup_, "the VPP server", 300.0,
               [&] { return !server_state(server_port_).is_null(); });
}

void HilRun::start_emulator() {
    std::vector<std::string> args = {self_,
                                     "emulate",
                                     a_.scenario,
                                     "--port",
                                     std::to_string(server_port_),
                                     "--vpp",
                                     fleet_.name,
                                     "--connections",
                                     std::to_string(a_.connections),
                                     "-q"};
    if (a_.lockstep) {
        args.insert(args.end(), {"--lockstep", "--steps", std::to_string(periods_)});
    } else {
        // It runs past the grid's end and is stopped with the rest.
        args.insert(args.end(), {"--speed", fmt::format("{}", a_.speed), "--steps",
                                 std::to_string(periods_ + periods_ / 10 + 60)});
    }
    emulator_ = &sup_.start("emulate", with_sets(args));
    say(a_.connections == 0
            ? fmt::format("emulator: {} devices, one connection each", devices_)
            : fmt::format("emulator: {} devices over {} connections", devices_, a_.connections));
    wait_ready(sup_, "the devices", 600.0, [&] {
        const auto j = server_state(server_port_);
        return j.is_object() &&
               j["vpp"][fleet_.name]["devices_online"].get<std::int64_t>() == devices_;
    });
}

void HilRun::start_bridge() {
    sup_.start("bridge",
               {self_, "bridge", "--listen-port", std::to_string(bridge_port_), "--server-port",
                std::to_string(server_port_), "--latency-ms", fmt::format("{}", a_.latency_ms),
                "--quantum-mw", fmt::format("{}", a_.quantum_mw)});
    wait_ready(sup_, "the bridge", 30.0, [&] { return port_open(bridge_port_); });
    say(fmt::format("bridge on 127.0.0.1:{} (latency {} ms, quantum {} MW)", bridge_port_,
                    a_.latency_ms, a_.quantum_mw));
}

int HilRun::run_grid() {
    std::vector<std::string> args = {self_,
                                     "run",
                                     a_.scenario,
                                     "--out",
                                     a_.out,
                                     "--vpp-server",
                                     fmt::format("127.0.0.1:{}", bridge_port_),
                                     "--operator-token",
                                     token_,
                                     "-q"};
    if (!a_.lockstep) args.insert(args.end(), {"--speed", fmt::format("{}", a_.speed)});
    Child& grid = sup_.start("grid", with_sets(args));
    say("grid process running");
    while (grid.running) {
        if (g_stop) {
            sup_.stop_all();
            fmt::print(stderr, "hil: interrupted; every child stopped (logs in {})\n",
                       logs_.string());
            return 130;
        }
        Child* c = sup_.poll();
        if (c && c != &grid && !(c == emulator_ && c->status == 0 && a_.lockstep))
            fail(describe(*c) + " during the run", *c);
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (!WIFEXITED(grid.status) || WEXITSTATUS(grid.status) != 0) fail(describe(grid), grid);
    return 0;
}

// The emulator's last line: request-to-grant as the devices see it.
nlohmann::json last_json_line(const fs::path& log_file) {
    nlohmann::json j;
    std::ifstream log(log_file);
    for (std::string line; std::getline(log, line);)
        if (!line.empty() && line.front() == '{') j = nlohmann::json::parse(line, nullptr, false);
    return j;
}

void HilRun::add_network_figures() {
    const auto state = server_state(server_port_);
    sup_.stop(*emulator_);  // a free-running emulator reports on SIGTERM; lockstep's has ended
    const nlohmann::json emu = last_json_line(logs_ / "emulate.log");
    sup_.stop_all();
    const fs::path summary_path = fs::path(a_.out) / "summary.json";
    std::ifstream in(summary_path);
    auto summary = nlohmann::ordered_json::parse(in, nullptr, false);
    in.close();
    if (summary.is_discarded() || !state.is_object())
        throw pg::core::IoError("hil: the run's summary.json or the server's state is unreadable");
    const auto& k = state["vpp"][fleet_.name]["counters"];
    nlohmann::ordered_json net;
    net["mode"] = a_.lockstep ? "lockstep" : "speed";
    if (!a_.lockstep) net["speed"] = a_.speed;
    net["devices"] = devices_;
    net["connections"] = a_.connections;
    net["bridge_latency_ms"] = a_.latency_ms;
    net["bridge_quantum_mw"] = a_.quantum_mw;
    // Requests decided over the network (in lockstep, the in-process run's count).
    net["requests"] = k["requests_decided"];
    net["requests_received"] = k["requests"];
    net["grants"] = k["grants"];
    net["statuses"] = k["statuses"];
    net["errors"] = k["errors"];
    // Round trips as the devices see them: from sending the frame that carries a request
    // to reading its grant or deny (lockstep: the wait for the grid's step included).
    if (emu.is_object() && emu.contains("request_to_reply_p50_ms")) {
        net["request_to_grant_p50_ms"] = emu["request_to_reply_p50_ms"];
        net["request_to_grant_p99_ms"] = emu["request_to_reply_p99_ms"];
    }
    // At the server, in lockstep: from a request's arrival to its step's decision (online,
    // a request is decided as it is read).
    if (a_.lockstep) {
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
    fs::remove_all(logs_);
    say(fmt::format("done in {:.1f} s: {} requests over the network; outputs in {}",
                    net["wall_s"].get<double>(), net["requests"].get<std::int64_t>(), a_.out));
}

}  // namespace

int run_hil(const HilArgs& a) {
    HilRun run(a);
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    run.start_server();
    run.start_emulator();
    run.start_bridge();
    if (const int rc = run.run_grid(); rc != 0) return rc;
    run.add_network_figures();
    return 0;
}
