// SPDX-License-Identifier: MIT
// A whole VPP's hubs without the network: registration, sequence numbers, decisions against
// the reference, and the packet ledger (OnlineHub), and a lockstep step's deadline
// (LockstepHub).
#include <gtest/gtest.h>

#include "net_test_support.hpp"
#include "packetgrid/net/lockstep_hub.hpp"
#include "packetgrid/net/online_hub.hpp"

namespace packetgrid::net {
namespace {

HubOptions options() {
    HubOptions o;
    o.credentials = testing::shared_test_credentials();
    o.coordinator.rule = pem::CoordinatorRule::kClosestToReference;
    return o;
}

// A 4.5 kW tank's hello with its own credential (or `token`).
Hello tank(std::uint32_t d, const std::string& token = "") {
    return Hello{d,   DeviceKind::kWaterHeater,
                 4.5, 0.0,
                 "",  token.empty() ? testing::device_token(d) : token};
}
Hello battery(std::uint32_t d) {
    return testing::battery_hello(d);
}

template <typename T>
const T& last(const Replies& r) {
    EXPECT_FALSE(r.empty());
    return std::get<T>(r.back().second);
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

ErrorCode last_error(const Replies& r) {
    return last<ProtocolError>(r).code;
}

TEST(OnlineHub, RegistersAuthenticatedDevicesOnly) {
    OnlineHub hub(options());
    Replies r;
    hub.handle(1, tank(5, "wrong"), 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kUnauthorized);
    hub.handle(1, Request{5, 1, PacketMode::kCharge, 0.5}, 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kNotRegistered);
    hub.handle(1, tank(5), 0.0, r);
    EXPECT_EQ(last<Welcome>(r).device, 5u);
    // The same id from another live connection is refused; the first keeps it.
    hub.handle(2, tank(5), 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kDuplicateDevice);
    hub.handle(2, Request{5, 1, PacketMode::kCharge, 0.5}, 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kNotRegistered);
    EXPECT_EQ(hub.counters().errors, 4);
}

TEST(OnlineHub, RefusesReplayedAndOutOfOrderSequenceNumbers) {
    OnlineHub hub(options());
    Replies r;
    hub.handle(1, tank(5), 0.0, r);
    hub.handle(1, status(5, 10, DeviceMode::kIdle, 0.0, 0.5), 0.0, r);
    hub.handle(1, Request{5, 10, PacketMode::kCharge, 0.5}, 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kReplayedSequence);
    hub.handle(1, Request{5, 9, PacketMode::kCharge, 0.5}, 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kReplayedSequence);
    // A device that reconnects keeps its history: the replay stays refused.
    hub.connection_closed(1, 1.0, r);
    hub.handle(3, tank(5), 1.0, r);
    hub.handle(3, Request{5, 10, PacketMode::kCharge, 0.5}, 1.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kReplayedSequence);
    hub.handle(3, Request{5, 11, PacketMode::kDischarge, 0.5}, 1.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kWrongMode);  // a tank cannot discharge
    EXPECT_EQ(hub.counters().errors_by_code[static_cast<int>(ErrorCode::kReplayedSequence)], 3);
}

// Heat pumps and EV chargers register with kinds of their own and, like tanks, only charge.
TEST(OnlineHub, HeatPumpsAndEvChargersRegisterAndMayNotDischarge) {
    OnlineHub hub(options());
    Replies r;
    std::uint32_t d = 7;
    for (const DeviceKind kind : {DeviceKind::kHeatPump, DeviceKind::kEvCharger}) {
        Hello h = tank(d);
        h.kind = kind;
        hub.handle(1, h, 0.0, r);
        hub.handle(1, status(d, 1, DeviceMode::kIdle, 0.0, 0.5), 0.0, r);
        hub.handle(1, Request{d, 2, PacketMode::kDischarge, 0.5}, 0.0, r);
        EXPECT_EQ(last_error(r), ErrorCode::kWrongMode) << to_string(kind);
        ++d;
    }
    EXPECT_EQ(hub.counters().errors_by_code[static_cast<int>(ErrorCode::kWrongMode)], 2);
}

TEST(OnlineHub, GrantsTowardTheReferenceAndAccountsForEveryPacket) {
    OnlineHub hub(options());
    Replies r;
    // Ten 4.5 kW tanks reporting 0 kW and no baseline; reference 20 kW: the closest rule
    // grants while |estimate + p - target| shrinks, i.e. 4 packets (18 kW; a 5th gives 22.5).
    for (std::uint32_t d = 0; d < 10; ++d) {
        hub.handle(1, tank(d), 0.0, r);
        hub.handle(1, status(d, 1, DeviceMode::kIdle, 0.0, 0.5), 0.0, r);
    }
    hub.reference(-1, 0.020, 0.0, r);
    hub.begin_period(2.0);
    int grants = 0;
    for (std::uint32_t d = 0; d < 10; ++d) {
        r.clear();
        hub.handle(1, Request{d, 2, PacketMode::kCharge, 0.5}, 2.0, r);
        grants += std::holds_alternative<Grant>(r.back().second);
    }
    EXPECT_EQ(grants, 4);
    EXPECT_EQ(hub.counters().packets_active, 4);
    // Device 0 opts out mid-packet; then the connection all of them share closes, and
    // every packet still running is lost.
    hub.handle(1, status(0, 3, DeviceMode::kOptedOut, 4.5, -0.01), 3.0, r);
    EXPECT_EQ(hub.counters().packets_opted_out, 1);
    hub.connection_closed(1, 4.0, r);
    const auto& c = hub.counters();
    EXPECT_EQ(c.packets_lost, 3);
    EXPECT_EQ(c.packets_active, 0);
    EXPECT_EQ(c.grants,
              c.packets_active + c.packets_completed + c.packets_opted_out + c.packets_lost);
}

TEST(OnlineHub, PacketsCompleteAtTheirEndAndStatusesMakeTheState) {
    OnlineHub hub(options());
    Replies r;
    hub.handle(1, battery(1), 0.0, r);
    hub.handle(1, status(1, 1, DeviceMode::kIdle, 0.0, 0.5, 6.5, 13.0), 0.0, r);
    hub.reference(-1, -0.005, 0.0, r);
    hub.begin_period(2.0);
    hub.handle(1, Request{1, 2, PacketMode::kDischarge, 0.5}, 2.0, r);
    ASSERT_TRUE(std::holds_alternative<Grant>(r.back().second));
    hub.handle(1, status(1, 3, DeviceMode::kDischarging, -5.0, 0.49, 6.4, 13.0), 4.0, r);
    const HubState s = hub.state(4.0);
    EXPECT_DOUBLE_EQ(s.p_mw, -0.005);
    EXPECT_DOUBLE_EQ(s.e_mwh, 0.0064);
    EXPECT_EQ(s.discharging, 1);
    hub.begin_period(2.0 + 180.0);
    EXPECT_EQ(hub.counters().packets_completed, 1);
    EXPECT_EQ(hub.counters().packets_active, 0);
}

TEST(OnlineHub, RefusesBadOptions) {
    HubOptions o;
    o.packet_s = 1.0;  // shorter than a period
    EXPECT_THROW(OnlineHub{o}, core::ConfigError);
    EXPECT_THROW(LockstepHub{o}, core::ConfigError);
}

// D4: a device's credential is its own; presenting another's gets the same refusal as a
// wrong token, and the real device is never locked out by a stranger's sequence numbers.
TEST(OnlineHub, AnotherDevicesCredentialIsRefused) {
    OnlineHub hub(options());
    Replies r;
    hub.handle(1, tank(6, testing::device_token(5)), 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kUnauthorized);
    hub.handle(1, Request{6, 9007199254740992ull, PacketMode::kCharge, 0.5}, 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kNotRegistered);
    hub.handle(2, tank(6), 0.0, r);
    EXPECT_EQ(last<Welcome>(r).device, 6u);
    hub.handle(2, Request{6, 1, PacketMode::kCharge, 0.5}, 0.0, r);
    EXPECT_FALSE(std::holds_alternative<ProtocolError>(r.back().second))
        << std::get<ProtocolError>(r.back().second).message;
    // Ids outside the credential file are strangers.
    hub.handle(3, tank(100000), 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kUnauthorized);
}

TEST(OnlineHub, ARevokedDeviceIsRefusedAtItsNextMessage) {
    OnlineHub hub(options());
    Replies r;
    hub.handle(1, tank(5), 0.0, r);
    hub.handle(1, status(5, 1, DeviceMode::kIdle, 0.0, 0.5), 0.0, r);
    Credentials revoked = testing::test_credentials();
    revoked.add_device("pem", 5, SecretHash::of(testing::device_token(5)), true);
    hub.set_credentials(std::make_shared<const Credentials>(revoked));
    hub.handle(1, Request{5, 2, PacketMode::kCharge, 0.5}, 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kRevoked);
    hub.connection_closed(1, 0.0, r);
    hub.handle(2, tank(5), 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kRevoked);
}

// D14: the first hello fixes a device's kind, rating and capacity.
TEST(OnlineHub, AHelloCannotChangeWhatADeviceRegistered) {
    OnlineHub hub(options());
    Replies r;
    hub.handle(1, tank(5), 0.0, r);
    Hello bigger = tank(5);
    bigger.rating_kw = 10000.0;
    hub.handle(1, bigger, 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kBadMessage);
    Hello other_kind = battery(5);
    hub.handle(1, other_kind, 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kBadMessage);
    hub.handle(1, tank(5), 0.0, r);  // the same hello again is fine (a reconnect says it)
    EXPECT_EQ(last<Welcome>(r).device, 5u);
}

// A hostile probe's finding: enrolled ids that had not connected yet said hello as 10,000 kW
// batteries and the VPP counted them. A device enrolled with its kind, rating and capacity
// may claim those or less, on its first hello and after a restart that forgot it alike.
TEST(OnlineHub, AHelloClaimingMoreThanTheEnrollmentIsRefused) {
    Credentials c = testing::test_credentials();
    c.add_device("pem", 7, SecretHash::of(testing::device_token(7)), false,
                 DeviceEnrollment{DeviceKind::kWaterHeater, 4.5, 0.0});
    c.add_device("pem", 8, SecretHash::of(testing::device_token(8)), false,
                 DeviceEnrollment{DeviceKind::kBattery, 5.0, 13.5 * 3.6e6});
    HubOptions o = options();
    o.credentials = std::make_shared<const Credentials>(c);
    OnlineHub hub(o);
    Replies r;
    Hello huge = battery(7);
    huge.rating_kw = 10000.0;
    hub.handle(1, huge, 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kImplausibleRegistration);
    Hello hotter = tank(7);
    hotter.rating_kw = 4.6;
    hub.handle(1, hotter, 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kImplausibleRegistration);
    Hello bigger = battery(8);
    bigger.e_cap_j = 14.0 * 3.6e6;
    hub.handle(1, bigger, 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kImplausibleRegistration);
    EXPECT_EQ(hub.counters().errors_by_code[static_cast<int>(ErrorCode::kImplausibleRegistration)],
              3);
    hub.handle(1, tank(7), 0.0, r);
    EXPECT_EQ(last<Welcome>(r).device, 7u);
    Hello within = battery(8);
    within.e_cap_j = 13.5 * 3.6e6;
    hub.handle(1, within, 0.0, r);
    EXPECT_EQ(last<Welcome>(r).device, 8u);
    // A device enrolled without a description still registers whatever it is, once.
    hub.handle(1, battery(9), 0.0, r);
    EXPECT_EQ(last<Welcome>(r).device, 9u);
}

// D2, D11: a report is bounded by the device's registration; a refused one changes nothing.
TEST(OnlineHub, ReportsOutsideTheRegistrationAreRefused) {
    OnlineHub hub(options());
    Replies r;
    hub.handle(1, tank(5), 0.0, r);
    hub.handle(1, status(5, 1, DeviceMode::kIdle, 0.0, 0.5), 0.0, r);
    std::uint64_t seq = 2;
    for (const Status& bad : {status(5, 0, DeviceMode::kDischarging, -4.5, 0.5),  // a tank
                              status(5, 0, DeviceMode::kCharging, 10000.0, 0.5),  // 10 MW
                              status(5, 0, DeviceMode::kIdle, 0.0, 0.5, -1e9, 13.0)}) {
        Status s = bad;
        s.seq = seq++;
        hub.handle(1, s, 0.0, r);
        EXPECT_EQ(last_error(r), ErrorCode::kImplausible);
    }
    const HubState st = hub.state(0.0);
    EXPECT_EQ(st.p_mw, 0.0);
    EXPECT_EQ(st.e_mwh, 0.0);
    // A battery registered with its capacity must keep reporting that capacity.
    Hello b = battery(7);
    b.e_cap_j = 13.0 * 3.6e6;
    hub.handle(2, b, 0.0, r);
    hub.handle(2, status(7, 1, DeviceMode::kIdle, 0.0, 0.5, 6.5, 14.0), 0.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kImplausible);
    const std::size_t replies = r.size();
    hub.handle(2, status(7, 2, DeviceMode::kIdle, 0.0, 0.5, 6.5, 13.0), 0.0, r);
    EXPECT_EQ(r.size(), replies);  // a report accepted has no reply
    EXPECT_EQ(hub.counters().statuses, 2);
}

// D2: one silent device cannot stop the publication; once its last report is older than
// the deadline it is counted missing (its last report stands in).
TEST(OnlineHub, ASilentDeviceIsCountedMissingAndTheStateGoesOn) {
    HubOptions o = options();
    o.report_deadline_s = 5.0;
    OnlineHub hub(o);
    Replies r;
    hub.handle(1, tank(0), 0.0, r);
    hub.handle(2, tank(1), 0.0, r);
    std::uint64_t seq = 1;
    hub.handle(2, status(1, 1, DeviceMode::kCharging, 4.5, 0.5), 0.0, r);
    for (int k = 1; k <= 10; ++k) {
        const double t = 2.0 * k;
        hub.handle(1, status(0, seq++, DeviceMode::kIdle, 0.0, 0.5), t - 0.5, r);
        hub.begin_period(t);
    }
    const auto published = hub.take_published();
    // Periods 2..10 are published (the first period's report waits for its "before").
    ASSERT_GE(published.size(), 8u);
    EXPECT_EQ(published.front().missing, 0);  // device 1's report is fresh at first
    EXPECT_EQ(published.back().missing, 1);   // 20 s after it, past the 5 s deadline
    EXPECT_DOUBLE_EQ(published.back().report.p_total_mw, 0.0045);  // its last report stands in
    EXPECT_GT(hub.counters().reports_missing, 0);
}

// A device that says hello and never reports holds the state back only until the deadline.
TEST(OnlineHub, ADeviceThatNeverReportsHoldsTheStateOnlyUntilTheDeadline) {
    HubOptions o = options();
    o.report_deadline_s = 5.0;
    OnlineHub hub(o);
    Replies r;
    hub.handle(1, tank(0), 0.0, r);
    hub.handle(2, tank(1), 0.0, r);  // never reports
    std::uint64_t seq = 1;
    std::size_t published = 0;
    for (int k = 1; k <= 6; ++k) {
        hub.handle(1, status(0, seq++, DeviceMode::kIdle, 0.0, 0.5), 2.0 * k - 0.5, r);
        hub.begin_period(2.0 * k);
        const auto p = hub.take_published();
        if (2.0 * k < 5.0) {
            EXPECT_TRUE(p.empty()) << "t = " << 2.0 * k;
        }
        published += p.size();
    }
    EXPECT_GT(published, 0u);
}

// Lockstep: a step closes at the report deadline with the silent device counted missing.
TEST(LockstepHub, ClosesAStepAtItsDeadline) {
    HubOptions o = options();
    o.report_deadline_s = 5.0;
    LockstepHub hub(o);
    Replies r;
    hub.handle(1, tank(0), 0.0, r);
    hub.handle(2, tank(1), 0.0, r);
    auto report = [&](std::uint32_t d, std::uint64_t seq, std::int64_t step) {
        Status s = status(d, seq, DeviceMode::kIdle, 0.0, 0.5);
        s.step = step;
        hub.handle(d + 1, s, 0.0, r);
    };
    report(0, 1, 0);
    report(1, 2, 0);
    report(0, 3, 1);  // device 1 says nothing of step 1
    hub.tick(1.0, r);
    EXPECT_TRUE(hub.take_published().empty());
    hub.tick(6.0, r);
    const auto p = hub.take_published();
    ASSERT_EQ(p.size(), 1u);
    EXPECT_EQ(p[0].step, 1);
    EXPECT_EQ(p[0].missing, 1);
    EXPECT_EQ(hub.counters().steps_incomplete, 1);
}

// Probe 8: one device's first report at step 10^15 once froze a lockstep VPP (the hub
// collected that step, which no other device reports). A device reports the open step or
// the next, never one before its own last: anything else is refused, counted, and the run
// goes on.
TEST(LockstepHub, RefusesAReportOutOfTurnAndTheStepsGoOn) {
    LockstepHub hub(options());
    Replies r;
    hub.handle(1, tank(0), 0.0, r);
    hub.handle(2, tank(1), 0.0, r);
    auto report = [&](std::uint32_t d, std::uint64_t seq, std::int64_t step) {
        r.clear();
        Status s = status(d, seq, DeviceMode::kIdle, 0.0, 0.5);
        s.step = step;
        hub.handle(d + 1, s, 0.0, r);
    };
    const auto implausible = static_cast<int>(ErrorCode::kImplausible);
    report(0, 1, 1'000'000'000'000'000);
    ASSERT_FALSE(r.empty());
    EXPECT_EQ(last_error(r), ErrorCode::kImplausible);
    EXPECT_NE(last<ProtocolError>(r).message.find("out of turn"), std::string::npos);
    EXPECT_EQ(hub.counters().errors_by_code[implausible], 1);
    report(0, 2, 0);
    report(1, 3, 0);
    report(0, 4, 1);
    report(0, 5, 0);  // back before its own last: would count it twice
    EXPECT_EQ(last_error(r), ErrorCode::kImplausible);
    report(1, 6, 3);  // past the next
    EXPECT_EQ(last_error(r), ErrorCode::kImplausible);
    EXPECT_EQ(hub.counters().errors_by_code[implausible], 3);
    report(1, 7, 1);
    const auto p = hub.take_published();
    ASSERT_EQ(p.size(), 1u);  // step 0 is the first's baseline; step 1 is whole
    EXPECT_EQ(p[0].step, 1);
    EXPECT_EQ(p[0].missing, 0);
}

// The durable part of a hub: what a restarted server restores. Packets still running keep
// counting in the power until they end; those that ended while it was down complete; the
// sequence marks stay, so a replay is refused; grants = active + completed + opted_out + lost.
TEST(OnlineHub, RestoresItsLedgerAndSequenceMarks) {
    HubOptions o = options();
    o.coordinator.rule = pem::CoordinatorRule::kGrantAll;
    OnlineHub first(o);
    Replies r;
    for (std::uint32_t d = 0; d < 4; ++d) {
        first.handle(1, tank(d), 0.0, r);
        first.handle(1, status(d, 1, DeviceMode::kIdle, 0.0, 0.5), 0.0, r);
    }
    first.begin_period(2.0);
    for (std::uint32_t d = 0; d < 3; ++d)
        first.handle(1, Request{d, 2, PacketMode::kCharge, 0.5}, 2.0, r);
    ASSERT_EQ(first.counters().packets_active, 3);
    const DurableHub saved = first.take_changes(true);
    EXPECT_EQ(saved.devices.size(), 4u);
    EXPECT_TRUE(first.take_changes(true).devices.empty());  // nothing changed since

    OnlineHub second(o);
    second.restore(saved, 100.0);  // "killed" at t = 2 s, back at 100 s: 180 s packets run on
    const auto& c = second.counters();
    EXPECT_EQ(c.recovered_packets, 3);
    EXPECT_EQ(c.packets_active, 3);
    EXPECT_EQ(c.grants,
              c.packets_active + c.packets_completed + c.packets_opted_out + c.packets_lost);
    EXPECT_DOUBLE_EQ(second.state(100.0).p_mw, 3 * 0.0045);  // the ledger, as no one reported
    second.handle(2, tank(0), 100.0, r);
    second.handle(2, Request{0, 2, PacketMode::kCharge, 0.5}, 100.0, r);
    EXPECT_EQ(last_error(r), ErrorCode::kReplayedSequence);
    // Still running: a new request is denied (the device has its packet).
    second.handle(2, Request{0, 3, PacketMode::kCharge, 0.5}, 100.0, r);
    EXPECT_TRUE(std::holds_alternative<Deny>(r.back().second));

    OnlineHub late(o);
    late.restore(saved, 400.0);  // back after the packets' end: they completed while down
    EXPECT_EQ(late.counters().packets_active, 0);
    EXPECT_EQ(late.counters().packets_completed, 3);
    EXPECT_EQ(late.counters().recovered_packets, 0);
}

}  // namespace
}  // namespace packetgrid::net
