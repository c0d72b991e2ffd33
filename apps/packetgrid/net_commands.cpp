// SPDX-License-Identifier: MIT
// `packetgrid vpp-server` and `packetgrid emulate` (DESIGN.md section 8, docs/protocol.md).
#include "net_commands.hpp"

#include <fmt/format.h>
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <nlohmann/json.hpp>
#include <thread>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/percentile.hpp"
#include "packetgrid/core/thread_pool.hpp"
#include "packetgrid/net/emulator.hpp"
#include "packetgrid/net/grid_link.hpp"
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

// The scenario's fleet VPPs as server hubs: same coordinator, period and packet length.
std::vector<pg::net::DeviceHubOptions> hubs_from(const pg::sim::Scenario& sc,
                                                 const std::string& token,
                                                 bool lockstep) {
    std::vector<pg::net::DeviceHubOptions> hubs;
    for (std::size_t i = 0; i < sc.vpps.size(); ++i) {
        const auto& v = sc.vpps[i];
        if (v.kind != "fleet") continue;
        pg::net::DeviceHubOptions h;
        h.vpp = v.name;
        h.step_s = v.vpp.fleet.device_step_s;
        h.packet_s = v.vpp.fleet.pem.packet_s;
        h.coordinator = v.vpp.coordinator;
        h.seed = pg::sim::vpp_seed(sc.seed, i);
        h.device_token = token;
        h.offer_mw = v.vpp.offer_mw;
        h.lockstep = lockstep;
        // The devices' first lockstep report is the burn-in's next-to-last step.
        h.step_offset = static_cast<std::uint64_t>(
            std::llround(v.vpp.fleet.burn_in_h * 3600.0 / v.vpp.fleet.device_step_s) - 1);
        hubs.push_back(h);
    }
    if (hubs.empty())
        throw pg::core::ConfigError(fmt::format("{}: no fleet VPP to serve", sc.source.string()));
    return hubs;
}

const pg::sim::VppSpec& fleet_spec(const pg::sim::Scenario& sc,
                                   const std::string& name,
                                   std::size_t* index) {
    for (std::size_t i = 0; i < sc.vpps.size(); ++i)
        if (sc.vpps[i].kind == "fleet" && (name.empty() || sc.vpps[i].name == name)) {
            *index = i;
            return sc.vpps[i];
        }
    throw pg::core::ConfigError(
        fmt::format("{}: no fleet VPP named '{}'", sc.source.string(), name));
}

}  // namespace

void add_grid_side_options(CLI::App& run, GridSideArgs& a) {
    run.add_option("--vpp-server", a.vpp_server,
                   "HIL: the fleet VPPs are run by the VPP server at host:port (its /ws/grid)");
    run.add_option("--operator-token", a.operator_token, "HIL: the server's operator token");
    run.add_option("--speed", a.speed,
                   "Pace the grid at this multiple of real time (1 = real time; default: "
                   "as fast as it runs)");
}

// Real-time pacing of the grid loop: each grid step starts at its wall-clock time (at the
// speed factor). Lateness is how late a step starts; an overrun is a step that starts more
// than one frame late, a missed deadline of the step before it.
struct Pacer {
    double speed = 1.0, frame_s = 0.01;
    std::chrono::steady_clock::time_point t0;
    bool started = false;
    std::vector<double> lateness_ms;
    std::int64_t overruns = 0;

    void before_step(double t_s) {
        const auto now = std::chrono::steady_clock::now();
        if (!started) {
            t0 = now;
            started = true;
        }
        const auto due = t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                  std::chrono::duration<double>(t_s / speed));
        if (now < due) std::this_thread::sleep_until(due);
        const double late_ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - due)
                .count();
        lateness_ms.push_back(late_ms);
        if (late_ms > 1e3 * frame_s / speed) ++overruns;
    }
    nlohmann::ordered_json summary() const {
        return {{"speed", speed},
                {"frame_ms", 1e3 * frame_s},
                {"frames", lateness_ms.size()},
                {"overruns", overruns},
                {"lateness_p50_ms", pg::core::percentile(lateness_ms, 0.5)},
                {"lateness_p99_ms", pg::core::percentile(lateness_ms, 0.99)},
                {"lateness_max_ms", pg::core::percentile(lateness_ms, 1.0)}};
    }
};

struct GridSide::Impl {
    std::unique_ptr<pg::net::GridLink> link;
    Pacer pacer;
};

GridSide::GridSide(const GridSideArgs& a, const pg::sim::Scenario& sc, pg::sim::RunOptions& opts)
    : impl_(std::make_unique<Impl>()) {
    if (a.speed < 0.0 || a.speed > 1e4)
        throw pg::core::ConfigError(fmt::format("--speed {} must be in [0, 1e4]", a.speed));
    if (!a.vpp_server.empty()) {
        const auto colon = a.vpp_server.rfind(':');
        pg::net::GridLinkOptions o;
        o.token = a.operator_token;
        try {
            if (colon == std::string::npos) throw std::invalid_argument("no port");
            o.host = a.vpp_server.substr(0, colon);
            const int port = std::stoi(a.vpp_server.substr(colon + 1));
            if (port <= 0 || port > 65535) throw std::invalid_argument("port");
            o.port = static_cast<std::uint16_t>(port);
        } catch (const std::exception&) {
            throw pg::core::ConfigError(
                fmt::format("--vpp-server '{}' must be host:port", a.vpp_server));
        }
        impl_->link = std::make_unique<pg::net::GridLink>(o);
        auto* link = impl_->link.get();
        for (const auto& v : sc.vpps)
            if (v.kind == "fleet" &&
                std::find(link->vpps().begin(), link->vpps().end(), v.name) == link->vpps().end())
                throw pg::core::ConfigError(
                    fmt::format("the VPP server does not run the scenario's VPP '{}'", v.name));
        opts.poll_commands = [link] {
            std::vector<pg::sim::RunOptions::ReceivedCommand> out;
            for (auto& text : link->take_commands()) {
                pg::sim::RunOptions::ReceivedCommand c;
                std::string why;
                if (!pg::sim::parse_operator_command(text, &c.command, &why)) {
                    fmt::print(stderr, "warning: operator command {} ignored: {}\n", text, why);
                    continue;
                }
                c.text = std::move(text);
                out.push_back(std::move(c));
            }
            return out;
        };
        opts.make_fleet_vpp = [link](std::size_t, const pg::sim::VppSpec& spec) {
            return std::make_unique<pg::net::RemoteVpp>(
                *link, spec.name, spec.vpp.fleet.device_step_s, spec.vpp.fleet.device_count());
        };
    }
    if (a.speed > 0.0) {
        impl_->pacer.speed = a.speed;
        impl_->pacer.frame_s = sc.grid.enabled ? sc.grid.options.step_s : sc.device_step_s;
        auto* pacer = &impl_->pacer;
        opts.mpc_off_thread = true;  // the grid loop never waits for a solve
        opts.before_grid_step = [pacer](std::int64_t, double t_s) { pacer->before_step(t_s); };
        opts.finish_summary = [pacer](nlohmann::ordered_json& s) {
            s["realtime"] = pacer->summary();
        };
    }
}

GridSide::~GridSide() = default;

void add_net_commands(CLI::App& app, NetArgs& a) {
    a.server_cmd = app.add_subcommand(
        "vpp-server", "Run the VPP as a live WebSocket server (devices at /ws/device)");
    auto* s = a.server_cmd;
    s->add_option("scenario", a.scenario,
                  "Scenario whose fleet VPPs are served (coordinator, period, packet)");
    s->add_option("--address", a.address, "Address to bind (default 127.0.0.1)");
    s->add_option("--port", a.port, "TCP port (default 8750; 0 picks a free one)");
    s->add_option("--device-token", a.device_token, "Token every device hello must carry");
    s->add_option("--operator-token", a.operator_token, "Bearer token of the operator API");
    s->add_option("--speed", a.speed, "Clock speed of the decision periods (default 1)");
    s->add_option("--duration-s", a.duration_s, "Stop after this many seconds (default: Ctrl-C)");
    s->add_option("--set", a.overrides, "Override a scenario key: key=value (repeatable)");
    s->add_option("--max-rate", a.max_rate,
                  "Messages per second one connection may send (default 200000)");
    s->add_flag("--lockstep", a.lockstep,
                "Decide each step's requests together when the grid's reference comes");

    a.emulate_cmd = app.add_subcommand(
        "emulate", "Emulate a scenario's PEM fleet as devices connecting to a VPP server");
    auto* e = a.emulate_cmd;
    e->add_option("scenario", a.scenario, "Scenario whose fleet is emulated")->required();
    e->add_option("--vpp", a.vpp, "Fleet VPP of the scenario (default: the first)");
    e->add_option("--address", a.address, "Server address (default 127.0.0.1)");
    e->add_option("--port", a.port, "Server port (default 8750)");
    e->add_option("--device-token", a.device_token, "Token of the devices' hellos");
    e->add_option("--connections", a.connections,
                  "Connections: 0 = one per device (single messages), K = K batched shards");
    e->add_option("--steps", a.steps, "Device steps to run (default: the scenario's duration)");
    e->add_option("--speed", a.speed, "1 = real time, 0 = as fast as the server answers");
    e->add_option("--set", a.overrides, "Override a scenario key: key=value (repeatable)");
    e->add_flag("--lockstep", a.lockstep, "Run each step when the server says so");
    e->add_flag("--quiet,-q", a.quiet, "No progress output");
}

int run_vpp_server(const NetArgs& a) {
    // A socket per device connection: lift the soft open-file limit to the hard one.
    rlimit files{};
    if (getrlimit(RLIMIT_NOFILE, &files) == 0 && files.rlim_cur < files.rlim_max) {
        files.rlim_cur = files.rlim_max;
        setrlimit(RLIMIT_NOFILE, &files);
    }
    pg::net::VppServerOptions o;
    o.address = a.address;
    o.port = a.port;
    o.operator_token = a.operator_token;
    o.speed = a.speed > 0.0 ? a.speed : 1.0;
    o.max_messages_per_s = a.max_rate;
    // Lockstep: each coordinator starts with the memory the in-process burn-in leaves it
    // (the predictive rule's ledger), from the same burn-in run here.
    std::vector<std::unique_ptr<pg::pem::FleetVpp>> burned;
    std::vector<const pg::pem::Coordinator*> warm;
    pg::core::ThreadPool pool(0);
    if (!a.scenario.empty()) {
        const auto sc = pg::sim::load_scenario(a.scenario, a.overrides);
        o.vpps = hubs_from(sc, a.device_token, a.lockstep);
        for (std::size_t i = 0; i < sc.vpps.size() && a.lockstep; ++i) {
            if (sc.vpps[i].kind != "fleet") continue;
            burned.push_back(std::make_unique<pg::pem::FleetVpp>(
                sc.vpps[i].vpp, pg::sim::vpp_seed(sc.seed, i), &pool));
            fmt::print(stderr, "vpp-server: burn-in of the coordinator of '{}'\n", sc.vpps[i].name);
            burned.back()->burn_in();
            warm.push_back(&burned.back()->coordinator());
        }
    } else {
        if (a.lockstep) throw pg::core::ConfigError("vpp-server: --lockstep needs a scenario");
        o.vpps.front().device_token = a.device_token;
    }
    o.check_command = [](const std::string& text, std::string* why) {
        pg::sim::OperatorCommand c;
        return pg::sim::parse_operator_command(text, &c, why);
    };
    pg::net::VppServer server(o, warm);
    server.start();
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    fmt::print(stderr,
               "vpp-server: listening on {}:{} (devices: /ws/device; operator: /api/state)\n",
               o.address, server.port());
    const auto start = std::chrono::steady_clock::now();
    while (!g_stop) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        if (a.duration_s > 0.0 &&
            std::chrono::steady_clock::now() - start > std::chrono::duration<double>(a.duration_s))
            break;
    }
    fmt::print("{}", server.state_json());
    server.stop();
    return 0;
}

int run_emulate(const NetArgs& a) {
    const auto sc = pg::sim::load_scenario(a.scenario, a.overrides);
    std::size_t index = 0;
    const auto& spec = fleet_spec(sc, a.vpp, &index);
    pg::core::ThreadPool pool(0);
    pg::pem::FleetVpp vpp(spec.vpp, pg::sim::vpp_seed(sc.seed, index), &pool);
    if (!a.quiet)
        fmt::print(stderr, "emulate: burn-in of '{}' ({} devices, {:.1f} h)\n", spec.name,
                   vpp.devices(), spec.vpp.fleet.burn_in_h);
    pg::net::EmulatorOptions o;
    o.lockstep = a.lockstep;
    // SIGTERM (packetgrid hil stopping a free-running emulator) ends the run with its report.
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    o.stop = &g_stop;
    if (a.lockstep) o.timeout_s = 120.0;  // the first go waits for the grid process to start
    o.host = a.address;
    o.port = a.port;
    o.vpp = spec.name;
    o.token = a.device_token;
    o.connections = a.connections;
    o.speed = a.speed;
    o.steps = a.steps > 0 ? a.steps
                          : static_cast<std::int64_t>(sc.duration_s / spec.vpp.fleet.device_step_s);
    std::int64_t next_print = 1;
    const auto report = pg::net::run_emulator(vpp, o, [&](const pg::net::EmulatorReport& r) {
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
