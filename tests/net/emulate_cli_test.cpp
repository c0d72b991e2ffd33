// SPDX-License-Identifier: MIT
// `packetgrid emulate` end to end against a live server on loopback: a real fleet's devices
// say hello, report and request over both layouts (one connection per device, batched
// shards), the server decides, and its ledger accounts for every packet; an emulator killed
// mid-run and started again is taken back.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "child_process.hpp"
#include "packetgrid/net/credentials.hpp"
#include "packetgrid/net/vpp_server.hpp"
#include "test_support.hpp"

namespace packetgrid::net {
namespace {

const std::string kCli = testing::cli();
const std::string kScenario = testing::scenario("fleet-tracking.toml");

// Every device of the largest fleet below its own credential: the server reads the
// credential file, the emulator the token file (packetgrid devices add --tokens-out).
struct DeviceCredentials {
    std::filesystem::path dir = testing::temp_dir("pg-emulate-creds");
    std::filesystem::path db = dir / "credentials.db", tokens = dir / "device.tokens";
    DeviceCredentials() {
        std::filesystem::create_directories(dir);
        CredentialStore store(db);
        write_token_file(tokens, store.add_devices("pem", 0, 2099));
    }
    ~DeviceCredentials() { std::filesystem::remove_all(dir); }
};
const DeviceCredentials& credentials() {
    static const DeviceCredentials c;
    return c;
}

VppServerOptions server_options() {
    VppServerOptions o;
    o.port = 0;
    o.credential_file = credentials().db;
    o.speed = 1000.0;  // decision periods of 2 ms: many periods within a short run
    // Unpaced emulated devices send far more than a real device's 100 messages a second.
    o.vpps.front().max_messages_per_device_s = 1e9;
    return o;
}

// Runs the CLI, returns its exit status and its standard output.
int emulate(std::uint16_t port, const std::string& args, std::string* out) {
    const std::string cmd = kCli + " emulate " + kScenario +
                            " --server ws://127.0.0.1:" + std::to_string(port) + " --tokens " +
                            credentials().tokens.string() +
                            " --unpaced -q --set vpp[0].burn_in_h=0.5 " + args + " 2>/dev/null";
    FILE* p = popen(cmd.c_str(), "r");
    char buf[4096];
    out->clear();
    while (p && fgets(buf, sizeof buf, p)) *out += buf;
    const int status = p ? pclose(p) : -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

void expect_every_packet_accounted(const nlohmann::json& c) {
    EXPECT_EQ(c["grants"].get<int>(),
              c["packets_active"].get<int>() + c["packets_completed"].get<int>() +
                  c["packets_opted_out"].get<int>() + c["packets_lost"].get<int>());
}

TEST(EmulateCli, BatchedShardsAndOneConnectionPerDeviceAreServed) {
    VppServer server(server_options());
    server.start();
    std::string out;
    // 2,000 tanks and 100 batteries over 3 batched shards, 30 steps.
    ASSERT_EQ(emulate(server.port(),
                      "--connections 3 --steps 30 --set vpp[0].devices[0].count=2000"
                      " --set vpp[0].devices[1].count=100",
                      &out),
              0);
    auto r = nlohmann::json::parse(out);
    EXPECT_GT(r["requests"].get<int>(), 0);
    EXPECT_EQ(r["grants"].get<int>() + r["denies"].get<int>(), r["requests"].get<int>());
    EXPECT_EQ(r["errors"], 0);
    auto s = nlohmann::json::parse(server.state_json())["vpp"]["pem"];
    EXPECT_EQ(s["counters"]["statuses"], 30 * 2100);  // every device reported every step
    EXPECT_EQ(s["counters"]["requests"], r["requests"]);
    EXPECT_EQ(s["counters"]["grants"], r["grants"]);
    expect_every_packet_accounted(s["counters"]);

    // The paper's layout: one connection per device (60 devices), single messages.
    VppServer second(server_options());
    second.start();
    ASSERT_EQ(emulate(second.port(),
                      "--connections 0 --steps 20 --set vpp[0].devices[0].count=50"
                      " --set vpp[0].devices[1].count=10",
                      &out),
              0);
    r = nlohmann::json::parse(out);
    EXPECT_EQ(r["errors"], 0);
    s = nlohmann::json::parse(second.state_json());
    EXPECT_EQ(s["server"]["connections_accepted"], 60);
    EXPECT_EQ(s["vpp"]["pem"]["counters"]["statuses"], 20 * 60);
    EXPECT_EQ(s["vpp"]["pem"]["counters"]["requests"], r["requests"]);
}

TEST(EmulateCli, AKilledEmulatorIsTakenBackWhenItRestarts) {
    VppServer server(server_options());
    server.start();
    const std::string fleet = " --set vpp[0].devices[0].count=500 --set vpp[0].devices[1].count=50";
    const auto dir = testing::temp_dir("pg-emulate-kill");
    std::filesystem::create_directories(dir);
    {
        testing::ChildProcess emulator(
            {"/bin/sh", "-c",
             "exec " + kCli + " emulate " + kScenario + " --server ws://127.0.0.1:" +
                 std::to_string(server.port()) + " --tokens " + credentials().tokens.string() +
                 " --speed 20 -q --connections 2 --set vpp[0].burn_in_h=0.5" + fleet},
            dir / "emulate.log");
        // Mid-run: every device has said hello and the fleet has made requests.
        ASSERT_TRUE(testing::eventually([&] {
            const auto s = nlohmann::json::parse(server.state_json())["vpp"]["pem"];
            return s["devices_online"] == 550 && s["counters"]["requests"] > 0;
        })) << emulator.log();
    }  // SIGKILL: its sockets vanish without a close frame
    // The server sees the dead sockets close: poll for it before the restart.
    nlohmann::json s;
    EXPECT_TRUE(testing::eventually([&] {
        s = nlohmann::json::parse(server.state_json())["vpp"]["pem"];
        return s["devices_online"] == 0;
    }));
    EXPECT_EQ(s["devices_online"], 0);
    EXPECT_EQ(s["devices"], 550);
    expect_every_packet_accounted(s["counters"]);
    std::filesystem::remove_all(dir);
    // The restarted emulator's sequence numbers start above the old ones (wall-clock
    // microseconds), and its devices' ids are free again once the old sockets closed.
    std::string out;
    ASSERT_EQ(emulate(server.port(), "--connections 2 --steps 10" + fleet, &out), 0);
    const auto r = nlohmann::json::parse(out);
    EXPECT_EQ(r["errors"], 0);
    EXPECT_EQ(r["reconnects"], 0);
    s = nlohmann::json::parse(server.state_json())["vpp"]["pem"];
    EXPECT_EQ(s["counters"]["errors"], 0);
    expect_every_packet_accounted(s["counters"]);
}

}  // namespace
}  // namespace packetgrid::net
