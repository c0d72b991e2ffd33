// SPDX-License-Identifier: MIT
// The durable state: `packetgrid vpp-server --state` killed with SIGKILL and started again
// with the same file restores the packet ledger, the sequence marks and the counters.
#include <gtest/gtest.h>

#include <memory>
#include <nlohmann/json.hpp>

#include "child_process.hpp"
#include "net_test_support.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/credentials.hpp"
#include "test_support.hpp"

namespace packetgrid::net {
namespace {

namespace fs = std::filesystem;
using testing::DeviceClient;
using testing::error_of;

// `packetgrid vpp-server --state` as a child process, on a port it picks (read back from its
// log), started again on another after a kill.
class ServerProcess {
  public:
    explicit ServerProcess(const fs::path& dir) : dir_(dir) {}
    void start() {
        const std::string db = (dir_ / "credentials.db").string(),
                          st = (dir_ / "state.db").string();
        process_ = std::make_unique<packetgrid::testing::ChildProcess>(
            std::vector<std::string>{packetgrid::testing::cli(), "vpp-server", "--port", "0",
                                     "--db", db, "--state", st, "--speed", "10"},
            dir_ / ("server-" + std::to_string(starts_++) + ".log"),
            std::vector<std::string>{"PACKETGRID_OPERATOR_TOKEN=op"});
        port_ = process_->await_listening_port();
        ASSERT_GT(port_, 0) << process_->log();
    }
    void kill_now() { process_.reset(); }  // SIGKILL
    std::uint16_t port() const { return port_; }
    nlohmann::json state() const {
        HttpRequest r;
        r.port = port_;
        r.bearer_token = "op";
        try {
            const auto res = http_request(r);
            if (res.status == 200) return nlohmann::json::parse(res.body);
        } catch (const core::IoError&) {
        }
        return {};
    }
    int post_reference(double p_ref_mw) const {
        HttpRequest r;
        r.port = port_;
        r.method = "POST";
        r.target = "/api/reference";
        r.body = nlohmann::json{{"vpp", "pem"}, {"p_ref_mw", p_ref_mw}}.dump();
        r.bearer_token = "op";
        return http_request(r).status;
    }

  private:
    fs::path dir_;
    int starts_ = 0;
    std::uint16_t port_ = 0;
    std::unique_ptr<packetgrid::testing::ChildProcess> process_;
};

Status idle(std::uint32_t d, std::uint64_t seq) {
    Status s;
    s.device = d;
    s.seq = seq;
    s.e_cap_j = 13.0 * 3.6e6;
    s.e_j = 6.5 * 3.6e6;
    s.z = 0.5;
    return s;
}

TEST(VppServerState, AServerKilledAndStartedAgainRestoresItsLedger) {
    const fs::path dir = packetgrid::testing::temp_dir("pg-state");
    fs::create_directories(dir);
    std::vector<std::string> token(4);
    {
        CredentialStore store(dir / "credentials.db");
        for (const auto& [id, t] : store.add_devices("pem", 0, 3)) token[id] = t;
    }
    ServerProcess server(dir);
    server.start();
    ASSERT_EQ(server.post_reference(1.0), 200);  // 1 MW up: every charge request is granted
    // The next period to begin takes the reference up: wait for one.
    const auto periods = [&] { return server.state()["vpp"]["pem"]["counters"]["periods"]; };
    const auto posted_at = periods();
    ASSERT_TRUE(posted_at.is_number());
    ASSERT_TRUE(packetgrid::testing::eventually([&] { return periods() > posted_at; }));
    {
        DeviceClient dev(server.port());
        std::vector<DeviceMessage> hellos, reports, requests;
        for (std::uint32_t d = 0; d < 4; ++d) {
            hellos.push_back(Hello{d, DeviceKind::kBattery, 5.0, 13.0 * 3.6e6, "", token[d]});
            reports.push_back(idle(d, 1));
        }
        for (std::uint32_t d = 0; d < 3; ++d)
            requests.push_back(Request{d, 2, PacketMode::kCharge, 0.5});
        dev.ask(hellos, true);
        dev.ws.send(encode_device_frame(reports, true), testing::kTimeout);
        const auto r = dev.ask(requests, true);
        ASSERT_EQ(r.size(), 3u);
        for (const auto& m : r) ASSERT_TRUE(std::holds_alternative<Grant>(m));
        // A grant a device has received is in the state file: the reply waits for the write.
        server.kill_now();
    }
    server.start();
    const auto s = server.state();
    ASSERT_TRUE(s.is_object());
    EXPECT_TRUE(s["recovery"]["restored"].get<bool>());
    EXPECT_GT(s["recovery"]["downtime_s"].get<double>(), 0.0);
    EXPECT_EQ(s["recovery"]["recovered_packets"], 3);
    const auto& v = s["vpp"]["pem"];
    const auto& c = v["counters"];
    EXPECT_EQ(c["grants"], 3);
    EXPECT_EQ(c["packets_active"], 3);
    EXPECT_EQ(c["grants"].get<int>(),
              c["packets_active"].get<int>() + c["packets_completed"].get<int>() +
                  c["packets_opted_out"].get<int>() + c["packets_lost"].get<int>());
    EXPECT_EQ(v["p_ref_mw"], 1.0);
    // The devices are offline: the VPP's power is the packets still running, 3 x 5 kW.
    EXPECT_NEAR(v["p_mw"].get<double>(), 0.015, 1e-12);
    EXPECT_NEAR(v["ledger_p_mw"].get<double>(), 0.015, 1e-12);
    // A device back: what it sent before the crash is a replay; its packet runs on.
    DeviceClient dev(server.port());
    ASSERT_TRUE(std::holds_alternative<Welcome>(
        dev.ask({Hello{0, DeviceKind::kBattery, 5.0, 13.0 * 3.6e6, "", token[0]}}).front()));
    EXPECT_EQ(error_of(dev.ask({Request{0, 2, PacketMode::kCharge, 0.5}})),
              ErrorCode::kReplayedSequence);
    EXPECT_TRUE(
        std::holds_alternative<Deny>(dev.ask({Request{0, 3, PacketMode::kCharge, 0.5}}).front()));
    // A registration survives too: device 0 cannot come back as something else.
    DeviceClient other(server.port());
    EXPECT_EQ(error_of(other.ask({Hello{3, DeviceKind::kWaterHeater, 4.5, 0.0, "", token[3]}})),
              ErrorCode::kBadMessage);
    server.kill_now();
    fs::remove_all(dir);
}

}  // namespace
}  // namespace packetgrid::net
