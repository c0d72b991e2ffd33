// SPDX-License-Identifier: MIT
// `packetgrid hil` and `packetgrid bridge`: the HIL layout on loopback (DESIGN.md section 8).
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

#include "net_commands.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/bridge.hpp"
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
    std::string body;
    try {
        if (pg::net::http_request("127.0.0.1", port, "GET", "/api/state", "", "", &body) != 200)
            return {};
    } catch (const pg::core::IoError&) {
        return {};
    }
    return nlohmann::json::parse(body, nullptr, false);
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
    h->add_option("--speed", a.speed, "Without --lockstep: multiple of real time (default 1)");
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

int run_hil(const HilArgs& a) {
    const auto sc = pg::sim::load_scenario(a.scenario, a.overrides);
    const pg::sim::VppSpec* fleet = nullptr;
    for (const auto& v : sc.vpps)
        if (v.kind == "fleet" && !fleet) fleet = &v;
    if (!fleet)
        throw pg::core::ConfigError(fmt::format("{}: hil needs a fleet VPP", sc.source.string()));
    if (!a.lockstep && !(a.speed > 0.0 && a.speed <= 1e3))
        throw pg::core::ConfigError(fmt::format("--speed {} must be in (0, 1000]", a.speed));
    if (a.connections < 0)
        throw pg::core::ConfigError("--connections must be 0 (one per device) or more");
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);

    const std::string self = fs::read_symlink("/proc/self/exe").string();
    const fs::path logs = fs::temp_directory_path() / fmt::format("packetgrid-hil-{}", getpid());
    fs::create_directories(logs);
    const std::uint16_t server_port = a.server_port > 0 ? a.server_port : free_port();
    const std::uint16_t bridge_port = free_port();
    const std::string token =
        !a.operator_token.empty()
            ? a.operator_token
            : fmt::format("{:016x}", std::random_device{}() * 0x9e3779b97f4a7c15ull);
    std::vector<std::string> sets;
    for (const auto& s : a.overrides) sets.insert(sets.end(), {"--set", s});
    auto with_sets = [&](std::vector<std::string> v) {
        v.insert(v.end(), sets.begin(), sets.end());
        return v;
    };
    const auto periods =
        static_cast<std::int64_t>(std::llround(sc.duration_s / fleet->vpp.fleet.device_step_s));
    auto say = [&](const std::string& s) {
        if (!a.quiet) fmt::print(stderr, "[hil] {}\n", s);
    };

    Supervisor sup(logs);
    const auto wall0 = std::chrono::steady_clock::now();
    // Our own emulator's shards carry whole fleets: no per-connection rate limit to speak of.
    std::vector<std::string> server_args = {
        self,  "vpp-server", a.scenario, "--port", std::to_string(server_port), "--operator-token",
        token, "--max-rate", "1e9"};
    if (a.lockstep)
        server_args.push_back("--lockstep");
    else
        server_args.insert(server_args.end(), {"--speed", fmt::format("{}", a.speed)});
    sup.start("vpp-server", with_sets(server_args));
    say(fmt::format("vpp-server on 127.0.0.1:{} ({})", server_port,
                    a.lockstep ? "lockstep" : fmt::format("speed {}", a.speed)));
    wait_ready(sup, "the VPP server", 300.0, [&] { return !server_state(server_port).is_null(); });

    std::vector<std::string> emu_args = {self,
                                         "emulate",
                                         a.scenario,
                                         "--port",
                                         std::to_string(server_port),
                                         "--vpp",
                                         fleet->name,
                                         "--connections",
                                         std::to_string(a.connections),
                                         "-q"};
    if (a.lockstep) {
        emu_args.insert(emu_args.end(), {"--lockstep", "--steps", std::to_string(periods)});
    } else {
        // It runs past the grid's end and is stopped with the rest.
        emu_args.insert(emu_args.end(), {"--speed", fmt::format("{}", a.speed), "--steps",
                                         std::to_string(periods + periods / 10 + 60)});
    }
    Child& emulator = sup.start("emulate", with_sets(emu_args));
    const auto devices = fleet->vpp.fleet.device_count();
    say(a.connections == 0
            ? fmt::format("emulator: {} devices, one connection each", devices)
            : fmt::format("emulator: {} devices over {} connections", devices, a.connections));
    wait_ready(sup, "the devices", 600.0, [&] {
        const auto j = server_state(server_port);
        return j.is_object() &&
               j["vpp"][fleet->name]["devices_online"].get<std::int64_t>() == devices;
    });

    sup.start("bridge",
              {self, "bridge", "--listen-port", std::to_string(bridge_port), "--server-port",
               std::to_string(server_port), "--latency-ms", fmt::format("{}", a.latency_ms),
               "--quantum-mw", fmt::format("{}", a.quantum_mw)});
    wait_ready(sup, "the bridge", 30.0, [&] { return port_open(bridge_port); });
    say(fmt::format("bridge on 127.0.0.1:{} (latency {} ms, quantum {} MW)", bridge_port,
                    a.latency_ms, a.quantum_mw));

    std::vector<std::string> grid_args = {self,
                                          "run",
                                          a.scenario,
                                          "--out",
                                          a.out,
                                          "--vpp-server",
                                          fmt::format("127.0.0.1:{}", bridge_port),
                                          "--operator-token",
                                          token,
                                          "-q"};
    if (!a.lockstep) grid_args.insert(grid_args.end(), {"--speed", fmt::format("{}", a.speed)});
    Child& grid = sup.start("grid", with_sets(grid_args));
    say("grid process running");
    while (grid.running) {
        if (g_stop) {
            sup.stop_all();
            fmt::print(stderr, "hil: interrupted; every child stopped (logs in {})\n",
                       logs.string());
            return 130;
        }
        Child* c = sup.poll();
        if (c && c != &grid && !(c == &emulator && c->status == 0 && a.lockstep)) {
            const std::string why = describe(*c);
            const std::string log = sup.log_of(*c);
            sup.stop_all();
            throw pg::core::IoError(
                fmt::format("hil: {} during the run:\n{}\n(logs in {})", why, log, logs.string()));
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (!WIFEXITED(grid.status) || WEXITSTATUS(grid.status) != 0) {
        const std::string log = sup.log_of(grid);
        sup.stop_all();
        throw pg::core::IoError(
            fmt::format("hil: {}:\n{}\n(logs in {})", describe(grid), log, logs.string()));
    }
    const auto state = server_state(server_port);
    sup.stop(emulator);  // a free-running emulator reports on SIGTERM; lockstep's has ended
    // The emulator's last line: request-to-grant as the devices see it.
    nlohmann::json emu;
    {
        std::ifstream log(logs / "emulate.log");
        for (std::string line; std::getline(log, line);)
            if (!line.empty() && line.front() == '{')
                emu = nlohmann::json::parse(line, nullptr, false);
    }
    sup.stop_all();

    // The network figures, from the server's counters, into the run's summary.json.
    const fs::path summary_path = fs::path(a.out) / "summary.json";
    std::ifstream in(summary_path);
    auto summary = nlohmann::ordered_json::parse(in, nullptr, false);
    in.close();
    if (summary.is_discarded() || !state.is_object())
        throw pg::core::IoError("hil: the run's summary.json or the server's state is unreadable");
    const auto& k = state["vpp"][fleet->name]["counters"];
    nlohmann::ordered_json net;
    net["mode"] = a.lockstep ? "lockstep" : "speed";
    if (!a.lockstep) net["speed"] = a.speed;
    net["devices"] = devices;
    net["connections"] = a.connections;
    net["bridge_latency_ms"] = a.latency_ms;
    net["bridge_quantum_mw"] = a.quantum_mw;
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
    if (a.lockstep) {
        net["server_decision_p50_ms"] = k["request_to_decision_p50_ms"];
        net["server_decision_p99_ms"] = k["request_to_decision_p99_ms"];
    }
    net["wall_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    summary["net"] = net;
    if (a.lockstep) summary["realtime"] = {{"mode", "lockstep (not paced)"}};
    const fs::path tmp = summary_path.string() + ".hil-tmp";
    {
        std::ofstream out(tmp);
        out << summary.dump(2) << "\n";
        if (!out) throw pg::core::IoError("hil: cannot write " + tmp.string());
    }
    fs::rename(tmp, summary_path);
    fs::remove_all(logs);
    say(fmt::format("done in {:.1f} s: {} requests over the network; outputs in {}",
                    net["wall_s"].get<double>(), net["requests"].get<std::int64_t>(), a.out));
    return 0;
}
