// SPDX-License-Identifier: MIT
// The server's logic without the network: registration, sequence numbers, decisions
// against the reference, and the packet ledger.
#include "packetgrid/net/device_hub.hpp"

#include <gtest/gtest.h>

namespace packetgrid::net {
namespace {

DeviceHubOptions options() {
    DeviceHubOptions o;
    o.device_token = "t0k";
    o.coordinator.rule = pem::CoordinatorRule::kClosestToReference;
    return o;
}

template <typename T>
const T& last(const std::vector<ServerMessage>& r) {
    EXPECT_FALSE(r.empty());
    return std::get<T>(r.back());
}

// A status report in the protocol's units (W, J) from kW and kWh.
Status status(std::uint32_t device,
              std::uint64_t seq,
              DeviceMode mode,
              double p_kw,
              double z,
              double e_kwh = 0.0,
              double e_cap_kwh = 0.0) {
    Status s;
    s.device = device;
    s.seq = seq;
    s.mode = mode;
    s.p_w = p_kw * 1e3;
    s.z = z;
    s.e_j = e_kwh * 3.6e6;
    s.e_cap_j = e_cap_kwh * 3.6e6;
    return s;
}

ErrorCode last_error(const std::vector<ServerMessage>& r) {
    return last<ProtocolError>(r).code;
}

TEST(DeviceHub, RegistersAuthenticatedDevicesOnly) {
    DeviceHub hub(options());
    std::vector<ServerMessage> r;
    hub.handle(1, Hello{5, DeviceKind::kWaterHeater, 4.5, "", "wrong"}, 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kUnauthorized);
    hub.handle(1, Request{5, 1, PacketMode::kCharge, 0.5}, 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kNotRegistered);
    hub.handle(1, Hello{5, DeviceKind::kWaterHeater, 4.5, "", "t0k"}, 0.0, r);
    EXPECT_EQ(last<Welcome>(r).device, 5u);
    // The same id from another live connection is refused; the first keeps it.
    hub.handle(2, Hello{5, DeviceKind::kWaterHeater, 4.5, "", "t0k"}, 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kDuplicateDevice);
    hub.handle(2, Request{5, 1, PacketMode::kCharge, 0.5}, 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kNotRegistered);
    EXPECT_EQ(hub.counters().errors, 4);
}

TEST(DeviceHub, RefusesReplayedAndOutOfOrderSequenceNumbers) {
    DeviceHub hub(options());
    std::vector<ServerMessage> r;
    hub.handle(1, Hello{5, DeviceKind::kWaterHeater, 4.5, "", "t0k"}, 0.0, r);
    hub.handle(1, status(5, 10, DeviceMode::kIdle, 0.0, 0.5), 0.0, r);
    hub.handle(1, Request{5, 10, PacketMode::kCharge, 0.5}, 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kReplayedSequence);
    hub.handle(1, Request{5, 9, PacketMode::kCharge, 0.5}, 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kReplayedSequence);
    // A device that reconnects keeps its history: the replay stays refused.
    hub.connection_closed(1, 1.0);
    hub.handle(3, Hello{5, DeviceKind::kWaterHeater, 4.5, "", "t0k"}, 1.0, r);
    hub.handle(3, Request{5, 10, PacketMode::kCharge, 0.5}, 1.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kReplayedSequence);
    hub.handle(3, Request{5, 11, PacketMode::kDischarge, 0.5}, 1.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kWrongMode);  // a tank cannot discharge
    EXPECT_EQ(hub.counters().errors_by_code[static_cast<int>(ErrorCode::kReplayedSequence)], 3);
}

TEST(DeviceHub, GrantsTowardTheReferenceAndAccountsForEveryPacket) {
    DeviceHub hub(options());
    std::vector<ServerMessage> r;
    // Ten 4.5 kW tanks reporting 0 kW and no baseline; reference 20 kW: the closest rule
    // grants while |estimate + p - target| shrinks, i.e. 4 packets (18 kW; a 5th gives 22.5).
    for (std::uint32_t d = 0; d < 10; ++d) {
        hub.handle(1, Hello{d, DeviceKind::kWaterHeater, 4.5, "", "t0k"}, 0.0, r);
        hub.handle(1, status(d, 1, DeviceMode::kIdle, 0.0, 0.5), 0.0, r);
    }
    hub.set_reference_mw(0.020);
    hub.begin_period(2.0);
    int grants = 0;
    for (std::uint32_t d = 0; d < 10; ++d) {
        r.clear();
        hub.handle(1, Request{d, 2, PacketMode::kCharge, 0.5}, 2.0, r);
        grants += std::holds_alternative<Grant>(r.back());
    }
    EXPECT_EQ(grants, 4);
    EXPECT_EQ(hub.counters().packets_active, 4);
    // Device 0 opts out mid-packet; then the connection all of them share closes, and
    // every packet still running is lost.
    hub.handle(1, status(0, 3, DeviceMode::kOptedOut, 4.5, -0.01), 3.0, r);
    EXPECT_EQ(hub.counters().packets_opted_out, 1);
    hub.connection_closed(1, 4.0);
    const auto& c = hub.counters();
    EXPECT_EQ(c.packets_lost, 3);
    EXPECT_EQ(c.packets_active, 0);
    EXPECT_EQ(c.grants,
              c.packets_active + c.packets_completed + c.packets_opted_out + c.packets_lost);
}

TEST(DeviceHub, PacketsCompleteAtTheirEndAndStatusesMakeTheState) {
    DeviceHub hub(options());
    std::vector<ServerMessage> r;
    hub.handle(1, Hello{1, DeviceKind::kBattery, 5.0, "", "t0k"}, 0.0, r);
    hub.handle(1, status(1, 1, DeviceMode::kIdle, 0.0, 0.5, 6.5, 13.0), 0.0, r);
    hub.set_reference_mw(-0.005);
    hub.begin_period(2.0);
    hub.handle(1, Request{1, 2, PacketMode::kDischarge, 0.5}, 2.0, r);
    ASSERT_TRUE(std::holds_alternative<Grant>(r.back()));
    hub.handle(1, status(1, 3, DeviceMode::kDischarging, -5.0, 0.49, 6.4, 13.0), 4.0, r);
    const HubState s = hub.state(4.0);
    EXPECT_DOUBLE_EQ(s.p_mw, -0.005);
    EXPECT_DOUBLE_EQ(s.e_mwh, 0.0064);
    EXPECT_EQ(s.discharging, 1);
    hub.begin_period(2.0 + 180.0);
    EXPECT_EQ(hub.counters().packets_completed, 1);
    EXPECT_EQ(hub.counters().packets_active, 0);
}

TEST(DeviceHub, RefusesBadOptions) {
    DeviceHubOptions o;
    o.packet_s = 1.0;  // shorter than a period
    EXPECT_THROW(DeviceHub{o}, std::exception);
}

}  // namespace
}  // namespace packetgrid::net
