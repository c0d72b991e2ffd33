// SPDX-License-Identifier: MIT
// The wire protocol: round trips and every kind of malformed frame (docs/protocol.md).
#include "packetgrid/net/protocol.hpp"

#include <gtest/gtest.h>

namespace packetgrid::net {
namespace {

ProtocolError only_error(const std::string& text) {
    const auto f = parse_device_frame(text, 100);
    EXPECT_EQ(f.items.size(), 1u) << text;
    const auto* e = std::get_if<ProtocolError>(&f.items.front());
    EXPECT_NE(e, nullptr) << text;
    return e ? *e : ProtocolError{};
}

Status status_for_test() {
    Status s;
    s.device = 7;
    s.seq = 13;
    s.step = 42;
    s.mode = DeviceMode::kCharging;
    s.on = true;
    s.z = 0.3125;
    s.p_w = 4500.0;
    s.p_base_w = 0.1 + 0.2;  // 0.30000000000000004: not a short decimal
    s.e_cap_j = 2.5 * 3.6e6;
    s.p_min_w = -1.0 / 3.0;
    s.optout_events = 1;
    return s;
}

TEST(Protocol, DeviceMessagesRoundTrip) {
    const std::vector<DeviceMessage> sent = {
        Hello{7, DeviceKind::kBattery, 5.0, 3.6e7, "pem", "secret"},
        Request{7, 12, PacketMode::kDischarge, 0.625}, status_for_test(), Heartbeat{}};
    for (bool batch : {false, true}) {
        std::vector<DeviceMessage> in = batch ? sent : std::vector<DeviceMessage>{sent[1]};
        const auto f = parse_device_frame(encode_device_frame(in, batch), 100);
        ASSERT_EQ(f.batch, batch);
        ASSERT_EQ(f.items.size(), in.size());
        for (const auto& item : f.items) ASSERT_TRUE(std::holds_alternative<DeviceMessage>(item));
    }
    const auto f = parse_device_frame(encode_device_frame(sent, true), 100);
    const auto& h = std::get<Hello>(std::get<DeviceMessage>(f.items[0]));
    EXPECT_EQ(h.device, 7u);
    EXPECT_EQ(h.kind, DeviceKind::kBattery);
    EXPECT_EQ(h.token, "secret");
    const auto& q = std::get<Request>(std::get<DeviceMessage>(f.items[1]));
    EXPECT_EQ(q.seq, 12u);
    EXPECT_EQ(q.mode, PacketMode::kDischarge);
    EXPECT_EQ(q.z, 0.625);
    const auto& s = std::get<Status>(std::get<DeviceMessage>(f.items[2]));
    // Doubles travel in their shortest exact form: the server sums what the device sent.
    const Status want = status_for_test();
    EXPECT_EQ(s.step, want.step);
    EXPECT_TRUE(s.on);
    EXPECT_EQ(s.p_w, want.p_w);
    EXPECT_EQ(s.p_base_w, want.p_base_w);
    EXPECT_EQ(s.e_cap_j, want.e_cap_j);
    EXPECT_EQ(s.p_min_w, want.p_min_w);
    EXPECT_EQ(s.optout_events, 1);
}

TEST(Protocol, ServerMessagesRoundTrip) {
    const std::vector<ServerMessage> sent = {
        Welcome{3, "pem", 180.0, 2.0}, Grant{3, 9, PacketMode::kCharge, 180.0}, Deny{4, 10},
        HeartbeatAck{1.5}, ProtocolError{ErrorCode::kReplayedSequence, "old \"seq\"", 4, 10}};
    std::vector<ServerMessage> got;
    std::string why;
    ASSERT_TRUE(parse_server_frame(encode_frame(sent, true), got, &why)) << why;
    ASSERT_EQ(got.size(), sent.size());
    EXPECT_EQ(std::get<Grant>(got[1]).seq, 9u);
    EXPECT_EQ(std::get<Deny>(got[2]).device, 4u);
    const auto& e = std::get<ProtocolError>(got[4]);
    EXPECT_EQ(e.code, ErrorCode::kReplayedSequence);
    EXPECT_EQ(e.message, "old \"seq\"");
    EXPECT_EQ(e.seq, 10);
}

TEST(Protocol, MalformedFramesAreErrorsNamingTheField) {
    EXPECT_EQ(only_error("{not json").code, ErrorCode::kBadJson);
    EXPECT_EQ(only_error("").code, ErrorCode::kBadJson);
    EXPECT_EQ(only_error(std::string(100, '[')).code, ErrorCode::kBadJson);  // nesting bomb
    EXPECT_EQ(only_error("[1,2]").code, ErrorCode::kBadMessage);
    EXPECT_EQ(only_error(R"({"type":"request","device":1,"seq":1,"mode":"charge","z":0.5})").code,
              ErrorCode::kUnsupportedVersion);
    EXPECT_EQ(only_error(R"({"v":2,"type":"heartbeat"})").code, ErrorCode::kUnsupportedVersion);
    const auto e =
        only_error(R"({"v":1,"type":"request","device":1,"seq":-3,"mode":"charge","z":0.5})");
    EXPECT_EQ(e.code, ErrorCode::kBadMessage);
    EXPECT_NE(e.message.find("'seq'"), std::string::npos) << e.message;
    EXPECT_EQ(e.device, 1);
    EXPECT_NE(only_error(R"({"v":1,"type":"request","device":1,"seq":2,"mode":"sideways","z":0.5})")
                  .message.find("'mode'"),
              std::string::npos);
    EXPECT_NE(only_error(
                  R"({"v":1,"type":"status","device":1,"seq":2,"mode":"idle","p_w":1e300,"z":0.5})")
                  .message.find("'p_w'"),
              std::string::npos);
    EXPECT_NE(
        only_error(R"({"v":1,"type":"hello","device":4294967296,"kind":"battery","rating_kw":5})")
            .message.find("'device'"),
        std::string::npos);
    // The field, never the value sent (errors do not echo input).
    EXPECT_EQ(only_error(R"({"v":1,"type":"teleport"})").message.find("teleport"),
              std::string::npos);
    EXPECT_NE(only_error(R"({"v":1,"type":"teleport"})").message.find("'type'"), std::string::npos);
}

TEST(Protocol, ABadItemInABatchSparesTheOthers) {
    const auto f = parse_device_frame(
        R"({"v":1,"type":"batch","items":[{"type":"heartbeat"},{"type":"request"},{"type":"heartbeat"}]})",
        100);
    ASSERT_EQ(f.items.size(), 3u);
    EXPECT_TRUE(std::holds_alternative<DeviceMessage>(f.items[0]));
    EXPECT_TRUE(std::holds_alternative<ProtocolError>(f.items[1]));
    EXPECT_TRUE(std::holds_alternative<DeviceMessage>(f.items[2]));
    EXPECT_EQ(only_error(R"({"v":1,"type":"batch","items":{}})").code, ErrorCode::kBadMessage);
    std::string big = R"({"v":1,"type":"batch","items":[)";
    for (int i = 0; i < 101; ++i) big += std::string(i ? "," : "") + R"({"type":"heartbeat"})";
    EXPECT_EQ(only_error(big + "]}").code, ErrorCode::kTooLarge);
}

}  // namespace
}  // namespace packetgrid::net

namespace packetgrid::net {
namespace {

std::string describe(const ParsedItem& item) {
    if (const auto* e = std::get_if<ProtocolError>(&item))
        return std::string("error ") + to_string(e->code) + ": " + e->message + " device " +
               std::to_string(e->device) + " seq " + std::to_string(e->seq);
    std::string out;
    append_json(std::get<DeviceMessage>(item), out);
    return out;
}

// Every kind of device a fleet holds can say hello; an unknown kind is refused.
TEST(Protocol, HelloNamesEveryKindOfDevice) {
    const auto f =
        parse_device_frame(R"({"v":1,"type":"batch","items":[)"
                           R"({"type":"hello","device":1,"kind":"heat_pump","rating_kw":3.5},)"
                           R"({"type":"hello","device":2,"kind":"ev_charger","rating_kw":7.2},)"
                           R"({"type":"hello","device":3,"kind":"solar_panel","rating_kw":5}]})",
                           100);
    ASSERT_EQ(f.items.size(), 3u);
    const auto* a = std::get_if<DeviceMessage>(&f.items[0]);
    const auto* b = std::get_if<DeviceMessage>(&f.items[1]);
    ASSERT_TRUE(a != nullptr && b != nullptr);
    EXPECT_EQ(std::get<Hello>(*a).kind, DeviceKind::kHeatPump);
    EXPECT_EQ(std::get<Hello>(*b).kind, DeviceKind::kEvCharger);
    EXPECT_STREQ(to_string(DeviceKind::kEvCharger), "ev_charger");
    EXPECT_TRUE(std::holds_alternative<ProtocolError>(f.items[2]));
}

// The flat scanner (compact frames, as our encoders write them) and the full parser (any
// other spelling of the same JSON) must read every item alike, good or bad.
TEST(Protocol, FastAndFullParsersReadEveryItemAlike) {
    const std::vector<std::string> items = {
        R"({"type":"hello","device":3,"kind":"battery","rating_kw":5,"token":"t"})",
        R"({"type":"request","device":3,"seq":9,"mode":"charge","z":0.30000000000000004})",
        R"({"type":"status","device":3,"seq":10,"mode":"idle","on":0,"z":-3.5,"p_w":-5000,)"
        R"("p_base_w":1e-7,"e_j":123456.78901234567,"e_cap_j":9e6,"p_max_w":4500,)"
        R"("p_min_w":-4500,"ramp_up_w_per_s":2.5E-1,"ramp_down_w_per_s":0,"step":41})",
        R"({"type":"heartbeat"})",
        R"({"type":"request","device":-3,"seq":9,"mode":"charge","z":0.5})",
        R"({"type":"request","device":3.0,"seq":9,"mode":"charge","z":0.5})",
        R"({"type":"request","device":3,"seq":18446744073709551615,"mode":"charge","z":0.5})",
        R"({"type":"request","device":3,"seq":9,"mode":"sideways","z":0.5})",
        R"({"type":"request","device":3,"seq":9,"mode":"charge","z":true})",
        R"({"type":"request","device":3,"seq":9,"mode":"charge"})",
        R"({"type":"status","device":3,"seq":11,"mode":"idle","z":0.5,"p_w":1e300})",
        R"({"type":"status","device":3,"seq":11,"mode":"idle","z":0.5,"p_w":1,"step":2.5})",
        R"({"type":"teleport","device":3})",
        R"({"device":3})",
        R"({"type":null})",
        R"({})",
        R"({"type":"hello","device":4,"kind":"water_heater","rating_kw":4.5,"vpp":"pem",)"
        R"("type":"heartbeat"})",
    };
    std::string compact = R"({"v":1,"type":"batch","items":[)";
    std::string spaced = R"({"v":1,"type":"batch","items": [)";
    for (std::size_t i = 0; i < items.size(); ++i) {
        compact += (i ? "," : "") + items[i];
        spaced += (i ? ", " : "") + items[i];
    }
    compact += "]}";
    spaced += "]}";
    const auto fast = parse_device_frame(compact, 100);
    const auto full = parse_device_frame(spaced, 100);
    ASSERT_EQ(fast.items.size(), items.size());
    ASSERT_EQ(full.items.size(), items.size());
    for (std::size_t i = 0; i < items.size(); ++i)
        EXPECT_EQ(describe(fast.items[i]), describe(full.items[i])) << items[i];
    // Single messages too.
    for (const auto& item : items) {
        const std::string one = "{\"v\":1," + item.substr(1);
        if (item == "{}") continue;
        EXPECT_EQ(describe(parse_device_frame(one, 100).items.at(0)),
                  describe(parse_device_frame(" " + one, 100).items.at(0)))
            << item;
    }
}

}  // namespace
}  // namespace packetgrid::net

#include "packetgrid/net/bridge.hpp"
#include "packetgrid/net/grid_protocol.hpp"

namespace packetgrid::net {
namespace {

TEST(GridProtocol, VppStateRoundTripsExactlyAndTheBridgeQuantizesIt) {
    pem::VirtualBatteryReport r;
    r.p_mw = 0.1 + 0.2;  // not a short decimal: must come back bit for bit
    r.p_total_mw = 4.123456789012345;
    r.e_mwh = 2.0 / 3.0;
    r.requests = 17;
    const std::string text = encode_vpp_state("pem", 42, r);
    GridServerMessage m;
    std::string why;
    ASSERT_TRUE(parse_grid_server_message(text, &m, &why)) << why;
    EXPECT_EQ(m.step, 42);
    EXPECT_EQ(m.report.p_mw, r.p_mw);
    EXPECT_EQ(m.report.p_total_mw, r.p_total_mw);
    EXPECT_EQ(m.report.e_mwh, r.e_mwh);
    EXPECT_EQ(m.report.requests, 17);
    // A 0.01 MW quantum: each MW and MWh value becomes a multiple of it (to within the
    // double rounding of k * 0.01); counts are left alone.
    ASSERT_TRUE(parse_grid_server_message(quantize_grid_message(text, 0.01), &m, &why));
    EXPECT_NEAR(m.report.p_total_mw, 4.12, 1e-12);
    EXPECT_NEAR(m.report.e_mwh, 0.67, 1e-12);
    EXPECT_EQ(m.report.requests, 17);
    EXPECT_EQ(quantize_grid_message(text, 0.0), text);
    // References travel up quantized too; other messages pass unchanged.
    GridMessage ref;
    ref.type = GridMessage::Type::kReference;
    ref.vpp = "pem";
    ref.p_ref_mw = 1.23456;
    GridMessage back;
    ASSERT_TRUE(
        parse_grid_message(quantize_grid_message(encode_grid_message(ref), 0.1), &back, &why));
    EXPECT_NEAR(back.p_ref_mw, 1.2, 1e-12);
    EXPECT_FALSE(parse_grid_message(R"({"v":1,"type":"reference","vpp":"pem","p_ref_mw":1e9})",
                                    &back, &why));
    EXPECT_NE(why.find("p_ref_mw"), std::string::npos);
}

// Found by grid_message_fuzz: the bridge quantizes whatever the grid side sends, so a "type"
// that is not a string, or a value whose quantum count overflows, must pass unchanged rather
// than throw (which ended the bridge) or turn into null.
TEST(GridProtocol, TheQuantizerPassesOnWhatItCannotRound) {
    const std::string odd_type = R"({"v":1,"type":1,"vpp":"pem","p_ref_mw":-1.65})";
    EXPECT_EQ(quantize_grid_message(odd_type, 0.01), odd_type);
    const std::string huge = R"({"v":1,"type":"reference","vpp":"pem","p_ref_mw":1e308})";
    EXPECT_NE(quantize_grid_message(huge, 1e-300).find("1e+308"), std::string::npos);
}

// Found by grid_message_fuzz (UBSan): a step written as 7e103 was converted to a 64-bit
// integer (undefined behaviour). Counts and steps are integers, report values finite numbers.
TEST(GridProtocol, AVppStateReadsIntegersAsIntegers) {
    pem::VirtualBatteryReport r;
    GridServerMessage m;
    std::string why;
    std::string text = encode_vpp_state("pem", 42, r);
    ASSERT_TRUE(parse_grid_server_message(text, &m, &why)) << why;
    const auto at = text.find("\"step\":42");
    ASSERT_NE(at, std::string::npos);
    EXPECT_FALSE(parse_grid_server_message(text.replace(at, 9, "\"step\":7e103"), &m, &why));
    EXPECT_NE(why.find("'step'"), std::string::npos) << why;
    text = encode_vpp_state("pem", 42, r);
    const auto req = text.find("\"requests\":0");
    ASSERT_NE(req, std::string::npos);
    EXPECT_FALSE(parse_grid_server_message(text.replace(req, 12, "\"requests\":0.5"), &m, &why));
    EXPECT_NE(why.find("'requests'"), std::string::npos) << why;
}

// D14 of the security review: numbers are read as what they are, never wrapped or coerced.
TEST(Protocol, StrictNumbersAndFlags) {
    // "on" and counts are integers 0/1, not 0.5.
    EXPECT_EQ(
        only_error(R"({"v":1,"type":"status","device":1,"seq":2,"mode":"idle","on":0.5,"z":0.5})")
            .code,
        ErrorCode::kBadMessage);
    // A version of 2^32 + 1 is not version 1.
    EXPECT_EQ(only_error(R"({"v":4294967297,"type":"heartbeat"})").code,
              ErrorCode::kUnsupportedVersion);
    // An empty batch is an error (with a reply), not nothing.
    EXPECT_EQ(only_error("[]").code, ErrorCode::kBadMessage);
}

TEST(GridProtocol, StrictVersionAndStepRange) {
    GridMessage m;
    std::string why;
    EXPECT_FALSE(
        parse_grid_message(R"({"v":4294967297,"type":"grid_hello","token":"t"})", &m, &why));
    EXPECT_FALSE(parse_grid_message(
        R"({"v":1,"type":"reference","vpp":"pem","step":18446744073709551615,"p_ref_mw":1})", &m,
        &why));
    EXPECT_NE(why.find("step"), std::string::npos) << why;
    EXPECT_TRUE(parse_grid_message(
        R"({"v":1,"type":"reference","vpp":"pem","step":12,"p_ref_mw":1})", &m, &why))
        << why;
    EXPECT_EQ(m.step, 12);
}

// An error once echoed 32 bytes of the peer's 'type'; errors never echo input
// (docs/security.md).
TEST(Protocol, AnUnknownTypeIsRefusedWithoutEchoingIt) {
    const std::string marker = "<script>alert(1)</script>abcdefg";  // 32 bytes
    for (const std::string& text :
         {R"({"v":1,"type":")" + marker + R"(","device":1})",
          R"({"v":1,"type":"batch","items":[{"type":")" + marker + R"("}]})"}) {
        const ProtocolError e = only_error(text);
        EXPECT_EQ(e.code, ErrorCode::kBadMessage);
        EXPECT_EQ(e.message.find("script"), std::string::npos) << e.message;
        EXPECT_NE(e.message.find("'type' must be"), std::string::npos) << e.message;
    }
    GridMessage m;
    std::string why;
    EXPECT_FALSE(parse_grid_message(R"({"v":1,"type":")" + marker + R"("})", &m, &why));
    EXPECT_EQ(why.find("script"), std::string::npos) << why;
}

// A grid_live event is bounded (it joins every dashboard's log); the sample naming the
// event's place is refused whole.
TEST(GridProtocol, ALiveSampleWithAnOversizeEventIsRefused) {
    GridMessage m;
    std::string why;
    const std::string fits(kMaxLiveEventBytes - 64, 'x'), over(kMaxLiveEventBytes, 'x');
    EXPECT_TRUE(parse_grid_message(
        encode_grid_live(R"({"t_s":1,"events":[{"text":")" + fits + R"("}]})"), &m, &why))
        << why;
    EXPECT_FALSE(parse_grid_message(
        encode_grid_live(R"({"t_s":1,"events":[{"kind":"a"},{"text":")" + over + R"("}]})"), &m,
        &why));
    EXPECT_NE(why.find("'sample.events' item 1"), std::string::npos) << why;
    EXPECT_FALSE(parse_grid_message(encode_grid_live(R"({"t_s":1,"events":{}})"), &m, &why));
    EXPECT_NE(why.find("'sample.events' must be an array"), std::string::npos) << why;
}

}  // namespace
}  // namespace packetgrid::net
