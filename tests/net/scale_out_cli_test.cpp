// SPDX-License-Identifier: MIT
// The sharded VPP as real processes (docs/scale-out.md): `packetgrid hil --shards N` starts
// a real nats-server (or a cluster of three), the aggregator, N vpp-server shards, the
// emulator, the bridge and the grid. In lockstep its outputs equal the in-process run's
// byte for byte whatever N; a NATS node killed mid-run changes nothing, a shard killed is
// started again and its devices rejoin, so is an aggregator; bad shard arguments
// and a broker that is not there are refused naming what.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>

#include "child_process.hpp"
#include "closed_port.hpp"
#include "packetgrid/net/broker_subjects.hpp"
#include "packetgrid/net/nats_connection.hpp"
#include "packetgrid/net/shard_protocol.hpp"
#include "packetgrid/net/ws_client.hpp"
#include "test_support.hpp"

namespace packetgrid::net {
namespace {

namespace fs = std::filesystem;
using testing::run_capture;
using testing::shell;
using testing::slurp;
using testing::temp_dir;

const std::string kCli = testing::cli();
const std::string kMpc = testing::scenario("paper-mpc.toml");
// paper-mpc with a fleet of 1,600 (a tenth) over 5 minutes: the load step at 3 min and two
// MPC solves are inside.
const std::string kSmall =
    " --set duration_s=300 --set vpp[1].devices[0].count=1500 --set vpp[1].devices[1].count=100";
// A broker that is not there: a port held bound and never listening (connections refused).
std::string no_broker(const testing::ClosedPort& port) {
    return "nats://" + port.address();
}

nlohmann::json summary_of(const fs::path& out) {
    return nlohmann::json::parse(slurp(out / "summary.json"));
}

TEST(ScaleOutCli, LockstepThroughOneTwoAndFourShardsOverWsAndMqttGivesTheInProcessRunsOutputs) {
    const fs::path dir = temp_dir("pg-scale-out");
    ASSERT_EQ(shell(kCli + " run " + kMpc + " --out " + (dir / "run").string() + " -q" + kSmall),
              0);
    const std::string expected = slurp(dir / "run" / "timeseries.csv");
    ASSERT_FALSE(expected.empty());
    const auto run = summary_of(dir / "run");
    struct Layout {
        int shards;
        std::string transport;
    };
    for (const Layout& l : {Layout{1, "ws"}, Layout{2, "ws"}, Layout{4, "ws"}, Layout{2, "mqtt"},
                            Layout{4, "mqtt"}}) {
        const std::string name = std::to_string(l.shards) + " shards over " + l.transport;
        const fs::path out = dir / (l.transport + std::to_string(l.shards));
        ASSERT_EQ(shell(kCli + " hil " + kMpc + " --lockstep --shards " + std::to_string(l.shards) +
                        " --transport " + l.transport + " --out " + out.string() + " -q" + kSmall),
                  0)
            << name;
        // Integer sums in any order and grants by priority key: the split changes nothing.
        EXPECT_TRUE(expected == slurp(out / "timeseries.csv")) << name;
        const auto net = summary_of(out)["net"];
        EXPECT_EQ(net["shards"], l.shards);
        EXPECT_EQ(net["transport"], l.transport);
        // Over MQTT every device link goes through the broker (a hostile probe found hil's
        // emulator on WebSockets whatever --transport said); over WebSockets none does.
        if (l.transport == "mqtt")
            EXPECT_GT(net["device_links_over_broker"].get<std::int64_t>(), 0) << name;
        else
            EXPECT_EQ(net["device_links_over_broker"], 0) << name;
        EXPECT_EQ(net["requests"], run["vpp"]["pem"]["requests"]);
        EXPECT_EQ(net["aggregator"]["requests_decided"], run["vpp"]["pem"]["requests"]);
        EXPECT_EQ(net["aggregator"]["grants"], net["grants"]);  // the shards granted its count
        EXPECT_EQ(net["aggregator"]["steps_shards_absent"], 0);
        EXPECT_EQ(net["errors"], 0);
        const auto& p = net["packets"];
        EXPECT_EQ(net["grants"].get<std::int64_t>(),
                  p["active"].get<std::int64_t>() + p["completed"].get<std::int64_t>() +
                      p["opted_out"].get<std::int64_t>() + p["lost"].get<std::int64_t>());
    }
    fs::remove_all(dir);
}

// The paper's layout through the broker: every device its own MQTT client and topic.
TEST(ScaleOutCli, LockstepWithAnMqttClientPerDeviceGivesTheSameOutputs) {
    const fs::path dir = temp_dir("pg-scale-out-mqtt");
    const std::string tiny =
        " --set duration_s=300 --set vpp[1].devices[0].count=300 --set vpp[1].devices[1].count=20";
    ASSERT_EQ(shell(kCli + " run " + kMpc + " --out " + (dir / "run").string() + " -q" + tiny), 0);
    ASSERT_EQ(shell(kCli + " hil " + kMpc + " --lockstep --shards 3 --transport mqtt " +
                    "--connections 0 --out " + (dir / "hil").string() + " -q" + tiny),
              0);
    EXPECT_TRUE(slurp(dir / "run" / "timeseries.csv") == slurp(dir / "hil" / "timeseries.csv"));
    EXPECT_EQ(summary_of(dir / "hil")["net"]["connections"], 0);
    fs::remove_all(dir);
}

// Finding 1 of a hostile probe: with the broker open to anyone on the host, a process that
// published next-step reports of 500 MW per shard made the grid see 1,000 MW from a fleet of
// 110 devices, and the run exited 0. Now a stranger cannot connect, and even a shard's own
// identity (read here from hil's private folder, as root can) cannot speak for another shard:
// the run's outputs are the clean run's, and nothing forged reached the aggregator.
TEST(ScaleOutCli, AForgerOnTheHostIsRefusedByTheBrokerAndChangesNothing) {
    const fs::path dir = temp_dir("pg-scale-out-forger");
    fs::create_directories(dir);
    ASSERT_EQ(shell(kCli + " run " + kMpc + " --out " + (dir / "run").string() + " -q" + kSmall),
              0);
    testing::ChildProcess hil({"/bin/sh", "-c",
                               "exec " + kCli + " hil " + kMpc + " --lockstep --shards 2 --out " +
                                   (dir / "hil").string() + kSmall},
                              dir / "hil.log");
    hil.stop_with(SIGTERM);
    const auto broker = hil.await_match(R"(nats-server: 1 node\(s\) at (nats://[0-9.:]+))");
    const auto aggregator =
        hil.await_match(R"(aggregator \(pid \d+\) on .*operator token in (\S+))");
    ASSERT_TRUE(broker && aggregator) << hil.log();
    NatsOptions stranger;
    stranger.url = (*broker)[1];
    EXPECT_THROW(NatsConnection{stranger}, BrokerError);
    const std::string conf = slurp(fs::path((*aggregator)[1]).parent_path() / "nats-0.conf");
    std::smatch m;
    ASSERT_TRUE(
        std::regex_search(conf, m, std::regex(R"re(user: "shard-1", password: "(\w+)")re")));
    NatsOptions shard1 = stranger;
    shard1.user = "shard-1";
    shard1.password = m[1];
    NatsConnection forger(shard1);
    for (std::int64_t step = 0; step < 120; ++step) {
        ShardReport r;
        r.vpp = "pem";
        r.shard = 0;
        r.shards = 2;
        r.step = step;
        r.sums.p_w.units = 500'000'000'000'000;  // 500 MW in uW
        r.devices = 1;
        forger.publish(shard_report_subject("pem", 0), encode(r));
    }
    forger.flush(60.0);
    ASSERT_EQ(hil.await_exit(900.0), 0) << hil.log();
    EXPECT_TRUE(slurp(dir / "run" / "timeseries.csv") == slurp(dir / "hil" / "timeseries.csv"));
    const auto net = summary_of(dir / "hil")["net"];
    EXPECT_EQ(net["aggregator"]["broker_refused"], 0);
    fs::remove_all(dir);
}

const std::string kMedium =
    " --set duration_s=1200 --set vpp[1].devices[0].count=3000 --set vpp[1].devices[1].count=100";

pid_t parent_of(pid_t pid) {
    // /proc/PID/stat: "pid (comm) state ppid ...", comm in parentheses (it may hold spaces).
    const std::string stat = slurp(fs::path("/proc") / std::to_string(pid) / "stat");
    const auto close = stat.rfind(')');
    if (close == std::string::npos) return 0;
    std::istringstream rest(stat.substr(close + 1));
    std::string state;
    pid_t ppid = 0;
    rest >> state >> ppid;
    return ppid;
}

// A process `pgrep -f PATTERN` names that descends from `root` (tests running side by side
// each start their own hil), or 0.
pid_t descendant_matching(pid_t root, const std::string& pattern) {
    int status = 0;
    std::istringstream pids(run_capture("pgrep -f '" + pattern + "'", &status));
    for (pid_t pid = 0; pids >> pid;)
        for (pid_t p = pid; p > 1; p = parent_of(p))
            if (p == root) return pid;
    return 0;
}

// The aggregator's /api/state (the token and port from hil's log); null if unreadable.
nlohmann::json aggregator_state(std::uint16_t port, const fs::path& token_file) {
    HttpRequest r;
    r.port = port;
    const std::string token = slurp(token_file);
    r.bearer_token = token.substr(0, token.find('\n'));
    try {
        const auto res = http_request(r);
        if (res.status == 200) return nlohmann::json::parse(res.body, nullptr, false);
    } catch (const std::exception&) {
    }
    return {};
}

// The step of kMedium's 600 at which a process is killed: a tenth of the run decided, the
// rest to go (the restart, the rejoin and the steps after it).
constexpr std::int64_t kKillAtStep = 60;

// Runs `hil HIL_ARGS` (paper-mpc, kMedium) and, once the aggregator has decided kKillAtStep
// steps, kills with SIGKILL the one process `pgrep -f PATTERN` names; returns hil's log once
// it has ended successfully (a failed assertion otherwise).
std::string run_hil_killing(const fs::path& dir,
                            const std::string& hil_args,
                            const std::string& pattern) {
    testing::ChildProcess hil({"/bin/sh", "-c",
                               "exec " + kCli + " hil " + kMpc + " --lockstep " + hil_args +
                                   " --out " + (dir / "hil").string() + kMedium},
                              dir / "hil.log");
    hil.stop_with(SIGTERM);  // hil stops its children on it; SIGKILL would orphan them
    const auto aggregator = hil.await_match(
        R"(aggregator \(pid \d+\) on https?://[^ ]*:(\d+) .*operator token in (\S+))");
    EXPECT_TRUE(aggregator) << hil.log();
    if (!aggregator) return hil.log();
    const auto port = static_cast<std::uint16_t>(std::stoi((*aggregator)[1]));
    const fs::path token = (*aggregator)[2];
    const bool mid_run = testing::eventually([&] {
        const auto s = aggregator_state(port, token);
        return s.is_object() && s["vpp"]["pem"]["counters"]["periods"] >= kKillAtStep;
    });
    EXPECT_TRUE(mid_run) << hil.log();
    const pid_t victim = descendant_matching(hil.pid(), pattern);
    EXPECT_GT(victim, 0) << "no process of this hil matches " << pattern;
    if (victim > 0) {
        EXPECT_EQ(kill(victim, SIGKILL), 0);
    }
    EXPECT_EQ(hil.await_exit(900.0), 0) << hil.log();
    return hil.log();
}

// grants = active + completed + opted out + lost: every packet a shard granted is accounted
// for, whatever became of it.
void expect_ledger_identity(const nlohmann::json& net) {
    const auto& p = net["packets"];
    EXPECT_EQ(net["grants"].get<std::int64_t>(),
              p["active"].get<std::int64_t>() + p["completed"].get<std::int64_t>() +
                  p["opted_out"].get<std::int64_t>() + p["lost"].get<std::int64_t>())
        << net.dump(1);
}

// One node of a three-node NATS cluster killed with SIGKILL while the grid runs: the clients
// fail over to the others within a reconnect wait (0.25 s), what the dead node carried is sent
// again within a second (far inside the 10 s report deadline), hil starts the node again,
// and the run's outputs are the in-process run's still.
TEST(ScaleOutCli, ANatsNodeOfThreeKilledMidRunChangesNothing) {
    const fs::path dir = temp_dir("pg-scale-out-kill");
    fs::create_directories(dir);
    ASSERT_EQ(shell(kCli + " run " + kMpc + " --out " + (dir / "run").string() + " -q" + kMedium),
              0);
    // hil's nodes only: their configuration files are in hil's private folder.
    const std::string log = run_hil_killing(dir, "--shards 2 --nats-cluster 3",
                                            "nats-server -c .*/packetgrid-hil-.*/nats-1.conf");
    EXPECT_NE(log.find("the clients fail over"), std::string::npos) << log;
    const auto net = summary_of(dir / "hil")["net"];
    EXPECT_EQ(net["nats_restarts"], 1);
    EXPECT_EQ(net["aggregator"]["steps_shards_absent"], 0);
    EXPECT_TRUE(slurp(dir / "run" / "timeseries.csv") == slurp(dir / "hil" / "timeseries.csv"));
    expect_ledger_identity(net);
    fs::remove_all(dir);
}

// A shard killed with SIGKILL mid-run: its devices' links break (over MQTT, where the broker
// keeps them open, the new shard's word that it started again breaks them), their requests
// are denied and the aggregator closes the step at its deadline without the shard (its last
// report standing in) unless the shard is back first; hil starts it again, the devices
// reconnect at their next step and the new shard takes that step up. The run goes to its end
// with every step in its outputs; they differ from the in-process run's from the kill on
// (requests were denied), so the checks are the documented outcome: the restart counted, the
// links reopened, and every packet the shards granted accounted for.
TEST(ScaleOutCli, AShardKilledMidRunIsStartedAgainAndItsDevicesRejoin) {
    const fs::path dir = temp_dir("pg-scale-out-shard-kill");
    fs::create_directories(dir);
    ASSERT_EQ(shell(kCli + " run " + kMpc + " --out " + (dir / "run").string() + " -q" + kMedium),
              0);
    const std::string run = slurp(dir / "run" / "timeseries.csv");
    for (const std::string transport : {"ws", "mqtt"}) {
        const fs::path at = dir / transport;
        fs::create_directories(at);
        const std::string log =
            run_hil_killing(at, "--shards 2 --transport " + transport, "vpp-server.*--shard 1/2");
        EXPECT_NE(log.find("shard-1 was killed by signal 9"), std::string::npos) << log;
        EXPECT_NE(log.find("shard-1 (pid"), std::string::npos) << log;
        const auto net = summary_of(at / "hil")["net"];
        EXPECT_EQ(net["shard_restarts"], 1) << transport;
        // Steps closed without the shard (steps_shards_absent): none if it was back before
        // its devices' next step (the step it died in was then decided with its report, and
        // its grants of it lost), one or more otherwise; either is the documented outcome.
        // Each of the shard's links (hil's default, 2 per shard) opened again once.
        EXPECT_EQ(net["device_reconnects"], 2) << transport;
        EXPECT_EQ(net["errors"], 0) << transport;
        expect_ledger_identity(net);
        // The shards' grants are the restarted shard's since its start: the aggregator
        // counted more (the dead shard's, and those of a cutoff it may not have lived to
        // apply).
        EXPECT_GT(net["aggregator"]["grants"].get<std::int64_t>(),
                  net["grants"].get<std::int64_t>())
            << transport;
        const std::string hil = slurp(at / "hil" / "timeseries.csv");
        EXPECT_EQ(std::count(hil.begin(), hil.end(), '\n'),
                  std::count(run.begin(), run.end(), '\n'))
            << transport;
    }
    fs::remove_all(dir);
}

// The aggregator killed with SIGKILL mid-run: the shards keep their undecided step's report
// and send it again each second, the bridge keeps the grid's side open and reconnects, hil
// starts the aggregator again; it takes the shards' step up, publishes that state again and
// the grid, hearing a state it answered, sends its reference again. The run goes to its end;
// its outputs differ from the in-process run's from the restart on (the new coordinator's
// ledger starts empty), so the checks are the documented outcome and the shards' ledgers.
TEST(ScaleOutCli, AnAggregatorKilledMidRunIsStartedAgainAndTakesUpTheShardsStep) {
    const fs::path dir = temp_dir("pg-scale-out-aggregator-kill");
    fs::create_directories(dir);
    ASSERT_EQ(shell(kCli + " run " + kMpc + " --out " + (dir / "run").string() + " -q" + kMedium),
              0);
    const std::string log = run_hil_killing(dir, "--shards 2", "packetgrid aggregator");
    EXPECT_NE(log.find("aggregator was killed by signal 9"), std::string::npos) << log;
    const auto net = summary_of(dir / "hil")["net"];
    EXPECT_EQ(net["aggregator_restarts"], 1);
    EXPECT_EQ(net["errors"], 0);
    EXPECT_EQ(net["device_reconnects"], 0);  // the devices never saw it
    expect_ledger_identity(net);
    // The new aggregator decided the steps from its start to the end, and granted what the
    // shards granted of them (a subset of all the shards' grants).
    const auto& a = net["aggregator"];
    EXPECT_GT(a["requests_decided"].get<std::int64_t>(), 0);
    EXPECT_LT(a["requests_decided"].get<std::int64_t>(), net["requests"].get<std::int64_t>());
    EXPECT_LE(a["grants"].get<std::int64_t>(), net["grants"].get<std::int64_t>());
    const std::string hil = slurp(dir / "hil" / "timeseries.csv");
    const std::string run = slurp(dir / "run" / "timeseries.csv");
    EXPECT_EQ(std::count(hil.begin(), hil.end(), '\n'), std::count(run.begin(), run.end(), '\n'));
    fs::remove_all(dir);
}

TEST(ScaleOutCli, RefusesBadShardArgumentsNamingWhat) {
    const testing::ClosedPort closed;
    const std::string down_broker = no_broker(closed);
    struct Case {
        std::string args, says;
    };
    const Case cases[] = {
        {" vpp-server " + kMpc + " --lockstep --shard 2/2 --nats " + down_broker,
         "the shard index must be in [0, 1]"},
        {" vpp-server " + kMpc + " --lockstep --shard 1 --nats " + down_broker, "is not I/N"},
        {" vpp-server " + kMpc + " --lockstep --shard 0/0 --nats " + down_broker,
         "the shard count must be in [1, 1024]"},
        {" vpp-server " + kMpc + " --lockstep --shard 0/2", "needs --nats"},
        {" vpp-server " + kMpc + " --shard 0/2 --nats " + down_broker, "lockstep only"},
        {" aggregator " + kMpc + " --shards 0 --nats " + down_broker, "--shards 0"},
        {" hil " + kMpc + " --shards 2 --out /nonexistent/x", "lockstep only"},
        {" hil " + kMpc + " --lockstep --shards 2 --transport mqtt --nats-cluster 3 --out /x",
         "single NATS node"},
        {" emulate " + kMpc + " --transport mqtt --mqtt localhost --shards 2", "is not host:port"},
        {" vpp-server " + kMpc + " --mqtt-devices", "--mqtt-devices is for a shard"},
    };
    for (const auto& c : cases) {
        int status = 0;
        const std::string out = run_capture(kCli + c.args, &status);
        EXPECT_EQ(status, 2) << c.args << "\n" << out;
        EXPECT_NE(out.find(c.says), std::string::npos) << c.args << "\n" << out;
    }
}

// A broker that is not there: each process says which URL it could not reach and exits 1;
// hil leaves no output folder behind.
TEST(ScaleOutCli, ABrokerThatIsDownAtStartIsAClearErrorAndNoOutputs) {
    const testing::ClosedPort closed;
    const std::string down_broker = no_broker(closed);
    for (const std::string& args :
         {" vpp-server " + kMpc + " --lockstep --port 0 --shard 0/2 --nats " + down_broker,
          " aggregator " + kMpc + " --port 0 --shards 2 --nats " + down_broker + kSmall}) {
        int status = 0;
        const std::string out = run_capture(kCli + args, &status);
        EXPECT_EQ(status, 1) << args << "\n" << out;
        EXPECT_NE(out.find(down_broker), std::string::npos) << args << "\n" << out;
    }
    const fs::path dir = temp_dir("pg-scale-out-nobroker");
    int status = 0;
    const std::string out = run_capture(kCli + " hil " + kMpc + " --lockstep --shards 2 --nats " +
                                            down_broker + " --out " + dir.string() + " -q" + kSmall,
                                        &status);
    EXPECT_NE(status, 0) << out;
    EXPECT_NE(out.find(down_broker), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(dir));
}

}  // namespace
}  // namespace packetgrid::net
