// SPDX-License-Identifier: MIT
// GridLink and RemoteVpp, the grid process's end of /ws/grid, against an in-memory peer
// that plays the VPP server: the handshake, lockstep periods, the online report's lag,
// operator commands, and a peer that refuses or breaks.
#include "packetgrid/net/grid_link.hpp"

#include <gtest/gtest.h>

#include <functional>
#include <mutex>

namespace packetgrid::net {
namespace {

// The server's side of the link, in memory: answers as `respond` says, synchronously.
class MemoryPeer final : public GridTransport {
  public:
    std::function<void(const GridMessage&)> respond;
    std::vector<GridMessage> received;

    void start(std::function<void(std::string)> on_frame,
               std::function<void(std::string)> on_failure) override {
        on_frame_ = std::move(on_frame);
        on_failure_ = std::move(on_failure);
    }
    void send(std::string frame) override {
        GridMessage m;
        std::string why;
        ASSERT_TRUE(parse_grid_message(frame, &m, &why)) << why;
        received.push_back(m);
        if (respond) respond(m);
    }
    const std::string& where() const override { return where_; }
    void deliver(const std::string& frame) { on_frame_(frame); }
    void break_link(const std::string& why) { on_failure_(why); }

  private:
    std::function<void(std::string)> on_frame_, on_failure_;
    std::string where_ = "memory://grid";
};

pem::VirtualBatteryReport report(double p_mw, double p_ref_mw) {
    pem::VirtualBatteryReport r;
    r.p_mw = p_mw;
    r.p_ref_mw = p_ref_mw;
    r.e_mwh = 1.25;
    return r;
}

GridLinkOptions quick() {
    GridLinkOptions o;
    o.token = "op";
    o.timeout_s = 0.2;
    return o;
}

// A lockstep server: welcome, the state at t = 0, and for each reference the state of the
// period it asked for.
std::unique_ptr<MemoryPeer> lockstep_peer(MemoryPeer** raw) {
    auto peer = std::make_unique<MemoryPeer>();
    MemoryPeer* p = peer.get();
    p->respond = [p](const GridMessage& m) {
        if (m.type == GridMessage::Type::kHello) {
            p->deliver(encode_grid_welcome({"pem"}, true));
            p->deliver(encode_vpp_state("pem", 0, report(0.0, 0.0)));
        } else {
            p->deliver(encode_vpp_state("pem", m.step + 1, report(0.9 * m.p_ref_mw, m.p_ref_mw)));
        }
    };
    *raw = p;
    return peer;
}

TEST(GridLink, LockstepRemoteVppGetsThePeriodItAskedFor) {
    MemoryPeer* peer = nullptr;
    GridLink link(lockstep_peer(&peer), quick());
    EXPECT_TRUE(link.lockstep());
    EXPECT_EQ(link.vpps(), std::vector<std::string>{"pem"});
    ASSERT_EQ(peer->received.size(), 1u);
    EXPECT_EQ(peer->received[0].token, "op");
    RemoteVpp vpp(link, "pem", 2.0, 100);
    vpp.burn_in();
    EXPECT_EQ(vpp.report().e_mwh, 1.25);
    const auto& r = vpp.step(2.0);
    EXPECT_EQ(r.p_ref_mw, 2.0);
    EXPECT_DOUBLE_EQ(r.p_mw, 1.8);
    vpp.step(-1.0);
    // Each reference answers the state received last: steps 0, then 1.
    ASSERT_EQ(peer->received.size(), 3u);
    EXPECT_EQ(peer->received[1].step, 0);
    EXPECT_EQ(peer->received[2].step, 1);
    EXPECT_EQ(peer->received[2].p_ref_mw, -1.0);
    EXPECT_EQ(vpp.devices(), 100);
    EXPECT_EQ(vpp.period_s(), 2.0);
}

// A server started again mid-run (the sharded layout's aggregator) lost the reference that
// answered the state it had published; it publishes that state again, and RemoteVpp sends
// the reference again instead of waiting for ever.
TEST(GridLink, LockstepRemoteVppSendsItsReferenceAgainWhenItHearsTheStateItAnswered) {
    auto peer = std::make_unique<MemoryPeer>();
    MemoryPeer* p = peer.get();
    int references = 0;
    p->respond = [p, &references](const GridMessage& m) {
        if (m.type == GridMessage::Type::kHello) {
            p->deliver(encode_grid_welcome({"pem"}, true));
            p->deliver(encode_vpp_state("pem", 4, report(0.0, 0.0)));
        } else if (++references == 1) {
            p->deliver(encode_vpp_state("pem", 4, report(0.0, 0.0)));  // the first is lost
        } else {
            p->deliver(encode_vpp_state("pem", m.step + 1, report(m.p_ref_mw, m.p_ref_mw)));
        }
    };
    GridLink link(std::move(peer), quick());
    RemoteVpp vpp(link, "pem", 2.0, 10);
    vpp.burn_in();
    EXPECT_EQ(vpp.step(1.5).p_ref_mw, 1.5);
    ASSERT_EQ(p->received.size(), 3u);  // hello, the reference, the reference again
    EXPECT_EQ(p->received[1].step, 4);
    EXPECT_EQ(p->received[2].step, 4);
    EXPECT_EQ(p->received[2].p_ref_mw, 1.5);
}

TEST(GridLink, OnlineRemoteVppReturnsTheLatestStateItHas) {
    auto peer = std::make_unique<MemoryPeer>();
    MemoryPeer* p = peer.get();
    p->respond = [p](const GridMessage& m) {
        if (m.type == GridMessage::Type::kHello) p->deliver(encode_grid_welcome({"pem"}, false));
    };
    GridLink link(std::move(peer), quick());
    EXPECT_FALSE(link.lockstep());
    RemoteVpp vpp(link, "pem", 2.0, 10);
    p->deliver(encode_vpp_state("pem", 7, report(0.5, 0.0)));
    vpp.burn_in();
    // The reference goes out (no step: the server latches it at its next period)...
    EXPECT_EQ(vpp.step(3.0).p_ref_mw, 0.0);  // ...and the report is still the server's last
    EXPECT_EQ(p->received.back().step, -1);
    EXPECT_EQ(p->received.back().p_ref_mw, 3.0);
    p->deliver(encode_vpp_state("pem", 8, report(2.5, 3.0)));
    EXPECT_EQ(vpp.step(3.0).p_mw, 2.5);  // a period later it shows
}

TEST(GridLink, OperatorCommandsAreHandedOverOnce) {
    MemoryPeer* peer = nullptr;
    GridLink link(lockstep_peer(&peer), quick());
    peer->deliver(encode_grid_control(R"({"command":"load_step","area":"int","delta_mw":-5})"));
    const auto c = link.take_commands();
    ASSERT_EQ(c.size(), 1u);
    EXPECT_NE(c[0].find("load_step"), std::string::npos);
    EXPECT_TRUE(link.take_commands().empty());
}

TEST(GridLink, APeerThatSaysNothingOrRefusesIsAnIoError) {
    EXPECT_THROW(GridLink(std::make_unique<MemoryPeer>(), quick()), core::IoError);
    auto refusing = std::make_unique<MemoryPeer>();
    MemoryPeer* p = refusing.get();
    p->respond = [p](const GridMessage&) { p->deliver(encode_grid_error("wrong token")); };
    try {
        GridLink link(std::move(refusing), quick());
        FAIL();
    } catch (const core::IoError& e) {
        EXPECT_NE(std::string(e.what()).find("wrong token"), std::string::npos) << e.what();
    }
}

TEST(GridLink, ABrokenLinkOrABadMessageStopsTheWaitingRun) {
    MemoryPeer* peer = nullptr;
    GridLink link(lockstep_peer(&peer), quick());
    RemoteVpp vpp(link, "pem", 2.0, 1);
    vpp.burn_in();
    peer->respond = nullptr;  // the server stops answering: the wait times out
    EXPECT_THROW(vpp.step(1.0), core::IoError);
    peer->deliver("{\"v\":1,\"type\":\"vpp_state\"}");  // a state without its fields
    GridServerMessage m;
    EXPECT_THROW(link.latest_state("pem", &m), core::IoError);

    MemoryPeer* second = nullptr;
    GridLink other(lockstep_peer(&second), quick());
    second->break_link("memory://grid: connection reset");
    EXPECT_THROW(other.wait_state("pem", 5), core::IoError);
}

}  // namespace
}  // namespace packetgrid::net
