// SPDX-License-Identifier: MIT
// The sharded VPP's broker messages (docs/scale-out.md, "Subjects and messages"): every
// parser takes any bytes, a message read is encoded and read again the same, a subject read
// back names what it was built from, and an aggregator and a shard given the bytes on each of
// their subjects refuse or take them without a crash.
#include <cstdint>
#include <string>

#include "fuzz_check.hpp"
#include "packetgrid/net/aggregator_hub.hpp"
#include "packetgrid/net/broker_subjects.hpp"
#include "packetgrid/net/shard_hub.hpp"
#include "packetgrid/net/shard_protocol.hpp"

using namespace packetgrid::net;

namespace {

template <class Message, class Parse>
void round_trip(const std::string& text, Parse parse) {
    Message m;
    std::string why;
    if (!parse(text, &m, &why)) return;
    const std::string once = encode(m);
    Message back;
    PG_FUZZ_CHECK(parse(once, &back, &why), "the encoder's text reads back");
    PG_FUZZ_CHECK(encode(back) == once, "encoding is a fixed point");
}

// A subject that reads as one of ours is built back the same from what it names.
void subject_round_trip(const std::string& text) {
    using Kind = BrokerSubject::Kind;
    const BrokerSubject s = parse_broker_subject(text);
    std::string built;
    switch (s.kind) {
        case Kind::kOther:
            return;
        case Kind::kShardReport:
            built = shard_report_subject(s.vpp, s.shard);
            break;
        case Kind::kShardEntries:
            built = shard_entries_subject(s.vpp, s.shard);
            break;
        case Kind::kQuery:
            built = query_subject(s.vpp);
            break;
        case Kind::kCutoff:
            built = cutoff_subject(s.vpp);
            break;
        case Kind::kDeviceUp:
            built = device_up_wildcard(s.vpp, s.shard);
            built.replace(built.find('*'), 1, s.client);
            break;
        case Kind::kDeviceDown:
            built = device_down_subject(device_up_wildcard(s.vpp, s.shard));
            built.replace(built.find('*'), 1, s.client);
            break;
        case Kind::kShardOnline:
            built = shard_online_subject(s.vpp, s.shard);
            break;
    }
    PG_FUZZ_CHECK(built == text, "a subject is what it names");
}

HubOptions options() {
    return HubOptions{};
}

// One of each, kept across inputs so that a sequence of messages reaches their later states.
AggregatorHub& aggregator() {
    static AggregatorHub h(options(), 4);
    return h;
}
ShardHub& shard() {
    static ShardHub h(options(), ShardPlace{1, 4});
    return h;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    round_trip<ShardReport>(text, parse_shard_report);
    round_trip<CutoffQuery>(text, parse_cutoff_query);
    round_trip<BucketEntries>(text, parse_bucket_entries);
    round_trip<CutoffDecision>(text, parse_cutoff_decision);
    subject_round_trip(text);
    Replies replies;
    std::string why;
    for (const std::string& subject :
         {shard_report_subject("pem", 1), shard_entries_subject("pem", 2)})
        (void)aggregator().broker_message(parse_broker_subject(subject), {subject, text}, 1.0,
                                          replies, &why);
    for (const std::string& subject : {query_subject("pem"), cutoff_subject("pem")})
        (void)shard().broker_message(parse_broker_subject(subject), {subject, text}, 1.0, replies,
                                     &why);
    // The input as a subject: whatever it reads as, a hub takes it or refuses it.
    (void)aggregator().broker_message(parse_broker_subject(text), {text, "{}"}, 1.0, replies, &why);
    Replies none;
    (void)aggregator().reference(0, 0.5, 2.0, none);
    aggregator().tick(100.0, none);
    shard().tick(100.0, none);
    // What they would send stays bounded across inputs.
    (void)aggregator().take_published();
    (void)aggregator().take_broker_messages();
    (void)shard().take_broker_messages();
    return 0;
}
