// SPDX-License-Identifier: MIT
// `packetgrid hil` end to end: the VPP server, the emulator, the bridge and the grid process
// as real processes on loopback. In lockstep the outputs equal the in-process run's byte
// for byte with every request crossing the network; a child that dies, or a Ctrl-C, stops
// them all.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "child_process.hpp"
#include "packetgrid/net/ws_client.hpp"
#include "test_support.hpp"

namespace packetgrid::net {
namespace {

namespace fs = std::filesystem;
const std::string kCli = testing::cli();
const std::string kScenarios = (testing::source_dir() / "scenarios").string() + "/";
// paper-mpc with a fleet of 1,600 (a tenth) over 5 minutes: the load step at 3 min and two
// MPC solves are inside, and the three processes' 12 h burn-ins take a second each.
const std::string kSmall =
    " --set duration_s=300 --set vpp[1].devices[0].count=1500 --set vpp[1].devices[1].count=100";

using testing::ChildProcess;
using testing::shell;
using testing::slurp;
using testing::temp_dir;

TEST(HilCli, LockstepGivesTheInProcessRunsOutputsWithEveryRequestOverTheNetwork) {
    const fs::path dir = temp_dir("pg-hil-lockstep");
    const std::string scenario = kScenarios + "paper-mpc.toml";
    ASSERT_EQ(
        shell(kCli + " run " + scenario + " --out " + (dir / "run").string() + " -q" + kSmall), 0);
    ASSERT_EQ(shell(kCli + " hil " + scenario + " --lockstep --connections 3 --out " +
                    (dir / "hil").string() + " -q" + kSmall),
              0);
    // Byte for byte: the server sums the devices' reports in the fleet's order and decides
    // each step's requests together, as in-process.
    const std::string a = slurp(dir / "run" / "timeseries.csv");
    ASSERT_FALSE(a.empty());
    EXPECT_TRUE(a == slurp(dir / "hil" / "timeseries.csv"));
    const auto run = nlohmann::json::parse(slurp(dir / "run" / "summary.json"));
    const auto hil = nlohmann::json::parse(slurp(dir / "hil" / "summary.json"));
    EXPECT_EQ(hil["net"]["requests"], run["vpp"]["pem"]["requests"]);
    EXPECT_EQ(hil["net"]["errors"], 0);
    EXPECT_GT(hil["net"]["request_to_grant_p99_ms"].get<double>(), 0.0);
    // Bridge latency delays every state and reference but, in lockstep, changes nothing.
    ASSERT_EQ(shell(kCli + " hil " + scenario + " --lockstep --latency-ms 2 --out " +
                    (dir / "late").string() + " -q" + kSmall),
              0);
    EXPECT_TRUE(a == slurp(dir / "late" / "timeseries.csv"));
    fs::remove_all(dir);
}

// The paper's own layout, one WebSocket per device, in lockstep: the same outputs again.
TEST(HilCli, LockstepWithOneConnectionPerDeviceGivesTheSameOutputs) {
    const fs::path dir = temp_dir("pg-hil-per-device");
    const std::string scenario = kScenarios + "paper-mpc.toml";
    const std::string small =
        " --set duration_s=300 --set vpp[1].devices[0].count=300 --set vpp[1].devices[1].count=20";
    ASSERT_EQ(shell(kCli + " run " + scenario + " --out " + (dir / "run").string() + " -q" + small),
              0);
    ASSERT_EQ(shell(kCli + " hil " + scenario + " --lockstep --connections 0 --out " +
                    (dir / "hil").string() + " -q" + small),
              0);
    const std::string a = slurp(dir / "run" / "timeseries.csv");
    ASSERT_FALSE(a.empty());
    EXPECT_TRUE(a == slurp(dir / "hil" / "timeseries.csv"));
    fs::remove_all(dir);
}

// The HIL layout over the AC phasor grid (docs/dynamics.md, "In the engine"): the MPC's run
// with the grid in GENROU machines, exciters and governors gives, in lockstep, the in-process
// run's outputs byte for byte, as over the DC grid.
TEST(HilCli, LockstepOverTheAcGridGivesTheInProcessRunsOutputs) {
    const fs::path dir = temp_dir("pg-hil-ac");
    const std::string scenario = kScenarios + "paper-mpc.toml";
    const std::string ac = kSmall + " --set grid.model=ac";
    ASSERT_EQ(shell(kCli + " run " + scenario + " --out " + (dir / "run").string() + " -q" + ac),
              0);
    ASSERT_EQ(shell(kCli + " hil " + scenario + " --lockstep --out " + (dir / "hil").string() +
                    " -q" + ac),
              0);
    const std::string a = slurp(dir / "run" / "timeseries.csv");
    ASSERT_NE(a.find("vm_min_pu"), std::string::npos);
    EXPECT_TRUE(a == slurp(dir / "hil" / "timeseries.csv"));
    fs::remove_all(dir);
}

// A paced hil run of paper-agc in the background, its log beside `out`.
std::unique_ptr<ChildProcess> start_hil(const fs::path& out) {
    auto hil = std::make_unique<ChildProcess>(
        std::vector<std::string>{kCli, "hil", kScenarios + "paper-agc.toml", "--speed", "20",
                                 "--out", out.string(), "--set", "vpp[1].devices[0].count=500",
                                 "--set", "vpp[1].devices[1].count=50"},
        out.string() + ".log");
    hil->stop_with(SIGTERM);  // hil stops its children on it; SIGKILL would orphan them
    return hil;
}

// hil's four children once the last of them, the grid process, runs (hil says so once each
// child before it is ready).
std::vector<pid_t> await_children(ChildProcess& hil) {
    if (!hil.await_match("grid process running")) return {};
    return testing::children_of(hil.pid());
}

// The child whose subcommand (argv[1]) is `subcommand`: vpp-server, emulate, bridge, run.
pid_t child_running(const std::vector<pid_t>& kids, const std::string& subcommand) {
    for (pid_t k : kids) {
        const auto args = testing::command_line_of(k);
        if (args.size() > 1 && args[1] == subcommand) return k;
    }
    return 0;
}

bool all_gone(const std::vector<pid_t>& pids) {
    return testing::eventually([&] {
        bool any = false;
        for (pid_t p : pids) any |= kill(p, 0) == 0;
        return !any;
    });
}

// The VPP server as hil's log names it: its pid and the port it was given.
struct ServerSeen {
    pid_t pid = 0;
    std::uint16_t port = 0;
};
std::optional<ServerSeen> await_server(ChildProcess& hil) {
    const auto m = hil.await_match(R"(vpp-server \(pid (\d+)\) on https?://[^ ]*:(\d+))");
    if (!m) return std::nullopt;
    return ServerSeen{std::stoi((*m)[1]), static_cast<std::uint16_t>(std::stoi((*m)[2]))};
}

// GET /api/state of the server on `port`; null if it cannot be read (yet, or any more).
nlohmann::json api_state(std::uint16_t port, const std::string& token) {
    HttpRequest r;
    r.port = port;
    r.bearer_token = token;
    try {
        const auto res = http_request(r);
        if (res.status == 200) return nlohmann::json::parse(res.body, nullptr, false);
    } catch (const std::exception&) {
    }
    return {};
}

TEST(HilCli, AChildsCrashStopsEveryChild) {
    const fs::path out = temp_dir("pg-hil-crash");
    const auto hil = start_hil(out);
    const auto kids = await_children(*hil);
    ASSERT_EQ(kids.size(), 4u) << hil->log();
    const pid_t emulator = child_running(kids, "emulate");
    ASSERT_GT(emulator, 0);
    kill(emulator, SIGKILL);
    EXPECT_NE(hil->await_exit(), 0);
    EXPECT_TRUE(all_gone(kids));
    EXPECT_FALSE(fs::exists(out / "summary.json"));  // no half-written result
    fs::remove_all(out);
    fs::remove(out.string() + ".log");
}

// Crash recovery in a paced run: the VPP server is killed with SIGKILL mid-run; hil starts
// it again from its state file, the emulator and the bridge reconnect, the run completes,
// and every packet granted before or after the crash is accounted for.
TEST(HilCli, AServerKilledMidRunIsStartedAgainFromItsState) {
    const fs::path dir = temp_dir("pg-hil-recovery");
    fs::create_directories(dir);
    const fs::path out = dir / "out", state = dir / "state.db", token = dir / "operator.token";
    ChildProcess hil({kCli, "hil", kScenarios + "paper-agc.toml", "--speed", "40", "--out",
                      out.string(), "--state", state.string(), "--operator-token-file",
                      token.string(), "--set", "duration_s=900", "--set",
                      "vpp[1].devices[0].count=500", "--set", "vpp[1].devices[1].count=50"},
                     dir / "hil.log");
    hil.stop_with(SIGTERM);
    const auto server = await_server(hil);
    ASSERT_TRUE(server) << hil.log();
    ASSERT_TRUE(hil.await_match("grid process running")) << hil.log();
    // Mid-run with packets running: a grant is in the state file before the device hears
    // of it (the reply waits for the write), so the server started again has them to
    // recover.
    const std::string op = testing::slurp(token).substr(0, testing::slurp(token).find('\n'));
    ASSERT_TRUE(testing::eventually([&] {
        const auto s = api_state(server->port, op);
        return s.is_object() && s["vpp"]["pem"]["counters"]["packets_active"].get<int>() >= 20;
    })) << hil.log();
    kill(server->pid, SIGKILL);
    ASSERT_EQ(hil.await_exit(600.0), 0) << hil.log();
    const auto summary = nlohmann::json::parse(slurp(out / "summary.json"));
    const auto& net = summary["net"];
    EXPECT_EQ(net["recovery"]["server_restarts"], 1) << hil.log();
    EXPECT_GT(net["recovery"]["recovered_packets"].get<int>(), 0);
    EXPECT_GT(net["recovery"]["downtime_s"].get<double>(), 0.0);
    const auto& p = net["packets"];
    EXPECT_EQ(net["grants"].get<int>(), p["active"].get<int>() + p["completed"].get<int>() +
                                            p["opted_out"].get<int>() + p["lost"].get<int>());
    EXPECT_GT(net["grants"].get<int>(), net["recovery"]["recovered_packets"].get<int>());
    fs::remove_all(dir);
}

// A server that exits on its own because its state cannot be kept (here its file deleted
// mid-run; a full or read-only disk alike) would meet the same at every restart: hil stops
// the run with the server's reason instead, non-zero, and writes no outputs.
TEST(HilCli, AServerThatCannotKeepItsStateStopsTheRunWithTheReason) {
    const fs::path dir = temp_dir("pg-hil-state-gone");
    fs::create_directories(dir);
    const fs::path out = dir / "out", state = dir / "state.db";
    ChildProcess hil({kCli, "hil", kScenarios + "paper-agc.toml", "--speed", "40", "--out",
                      out.string(), "--state", state.string(), "--set", "duration_s=900", "--set",
                      "vpp[1].devices[0].count=500", "--set", "vpp[1].devices[1].count=50"},
                     dir / "hil.log");
    hil.stop_with(SIGTERM);
    ASSERT_TRUE(hil.await_match("grid process running")) << hil.log();
    const auto kids = testing::children_of(hil.pid());
    fs::remove(state);
    EXPECT_EQ(hil.await_exit(600.0), 1) << hil.log();
    const std::string log = hil.log();
    EXPECT_NE(log.find("vpp-server exited with status 1 during the run"), std::string::npos) << log;
    EXPECT_NE(log.find("the state file was deleted"), std::string::npos) << log;
    EXPECT_EQ(log.find("started again"), std::string::npos) << log;
    EXPECT_TRUE(all_gone(kids));
    EXPECT_FALSE(fs::exists(out / "summary.json"));
    fs::remove_all(dir);
}

TEST(HilCli, CtrlCStopsEveryChild) {
    const fs::path out = temp_dir("pg-hil-sigint");
    const auto hil = start_hil(out);
    const auto kids = await_children(*hil);
    ASSERT_EQ(kids.size(), 4u) << hil->log();
    hil->signal(SIGINT);
    EXPECT_EQ(hil->await_exit(), 130);
    EXPECT_TRUE(all_gone(kids));
    fs::remove_all(out);
    fs::remove(out.string() + ".log");
}

}  // namespace
}  // namespace packetgrid::net

namespace packetgrid::net {
namespace {

// The operator's API end to end: POST /api/control on the server, through the bridge, into
// the grid process's engine, which applies the command and logs it.
TEST(HilCli, OperatorCommandsReachTheGridProcess) {
    const fs::path out = temp_dir("pg-hil-operator");
    // The operator's token, in a file only its owner reads (never on a command line).
    const fs::path token_file = out.string() + ".token";
    {
        std::ofstream t(token_file);
        t << "op-token-5f3c9a1e7b2d\n";
    }
    fs::permissions(token_file, fs::perms::owner_read | fs::perms::owner_write);
    ChildProcess hil(
        {kCli, "hil", kScenarios + "paper-mpc.toml", "--speed", "20", "--out", out.string(),
         "--operator-token-file", token_file.string(), "--set", "duration_s=300", "--set",
         "vpp[1].devices[0].count=500", "--set", "vpp[1].devices[1].count=50"},
        out.string() + ".log");
    hil.stop_with(SIGTERM);
    const auto server = await_server(hil);  // on a port hil picked
    ASSERT_TRUE(server) << hil.log();
    const std::string step = R"({"command":"load_step","area":"int","delta_mw":-10})";
    HttpRequest post;
    post.port = server->port;
    post.method = "POST";
    post.target = "/api/control";
    post.body = step;
    post.bearer_token = "op-token-5f3c9a1e7b2d";
    HttpResponse res;
    // Until the grid process is connected the server answers 409 (or is not up yet).
    testing::eventually(
        [&] {
            try {
                res = http_request(post);
            } catch (const std::exception&) {
                res.status = 0;
            }
            return res.status == 200;
        },
        testing::kHangDeadlineS, 100);
    ASSERT_EQ(res.status, 200) << res.body;
    // D3 of docs/security.md: while the run goes on, no process's command line (which every
    // user of the host may read) holds the token.
    for (const auto& entry : fs::directory_iterator("/proc")) {
        std::ifstream cmdline(entry.path() / "cmdline", std::ios::binary);
        const std::string args((std::istreambuf_iterator<char>(cmdline)), {});
        EXPECT_EQ(args.find("op-token-5f3c9a1e7b2d"), std::string::npos) << entry.path();
    }
    HttpRequest anonymous = post;
    anonymous.bearer_token.clear();
    EXPECT_EQ(http_request(anonymous).status, 401);
    HttpRequest bad = post;
    bad.body = R"({"command":"agc_gain","area":"int","ki_per_s":-1})";
    res = http_request(bad);
    EXPECT_EQ(res.status, 400);
    EXPECT_NE(res.body.find("ki_per_s"), std::string::npos);
    ASSERT_EQ(hil.await_exit(), 0) << hil.log();
    const auto summary = nlohmann::json::parse(slurp(out / "summary.json"));
    int applied = 0;
    for (const auto& e : summary["events"])
        applied += e["kind"] == "operator" && e["applied"].get<bool>() &&
                   e["command"]["command"] == "load_step";
    EXPECT_EQ(applied, 1);
    EXPECT_EQ(summary["realtime"]["speed"].get<double>(), 20.0);
    fs::remove_all(out);
    fs::remove(token_file);
    fs::remove(out.string() + ".log");
}

}  // namespace
}  // namespace packetgrid::net

namespace packetgrid::net {
namespace {

using testing::run_capture;

// Bad arguments are refused before any child starts, with the reason and a non-zero status
// (2 for a configuration error).
TEST(HilCli, RefusesBadArgumentsBeforeStartingAnything) {
    const fs::path out = temp_dir("pg-hil-bad");
    int status = 0;
    std::string text = run_capture(
        kCli + " hil " + kScenarios + "paper-agc.toml --speed 0 --out " + out.string(), &status);
    EXPECT_EQ(status, 2);
    EXPECT_NE(text.find("--speed"), std::string::npos) << text;
    text =
        run_capture(kCli + " hil " + kScenarios +
                        "paper-agc.toml --lockstep --set vpp[1].kind=battery --out " + out.string(),
                    &status);
    EXPECT_EQ(status, 2) << text;
    text = run_capture(
        kCli + " hil " + kScenarios + "nowhere.toml --lockstep --out " + out.string(), &status);
    EXPECT_EQ(status, 1) << text;  // a missing file is an I/O error, as for run
    EXPECT_NE(text.find("nowhere.toml"), std::string::npos) << text;
    EXPECT_FALSE(fs::exists(out / "summary.json"));
    fs::remove_all(out);
}

}  // namespace
}  // namespace packetgrid::net
