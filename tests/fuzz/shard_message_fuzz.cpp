// SPDX-License-Identifier: MIT
// The sharded VPP's broker messages (docs/scale-out.md, "Subjects and messages"): every
// parser takes any bytes, a message read is encoded and read again the same, and an
// aggregator and a shard given the bytes on each of their subjects refuse or take them
// without a crash.
#include <cstdint>
#include <string>

#include "fuzz_check.hpp"
#include "packetgrid/net/device_hub.hpp"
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

DeviceHubOptions options(HubRole role) {
    DeviceHubOptions o;
    o.lockstep = true;
    o.role = role;
    o.shards = 4;
    o.shard = 1;
    return o;
}

// One of each, kept across inputs so that a sequence of messages reaches their later states.
DeviceHub& aggregator() {
    static DeviceHub h(options(HubRole::kAggregator));
    return h;
}
DeviceHub& shard() {
    static DeviceHub h(options(HubRole::kShard));
    return h;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    round_trip<ShardReport>(text, parse_shard_report);
    round_trip<CutoffQuery>(text, parse_cutoff_query);
    round_trip<BucketEntries>(text, parse_bucket_entries);
    round_trip<CutoffDecision>(text, parse_cutoff_decision);
    AddressedReplies replies;
    std::string why;
    for (const std::string& subject :
         {shard_report_subject("pem", 1), shard_entries_subject("pem", 2)})
        (void)aggregator().handle_broker_message({subject, text}, 1.0, replies, &why);
    for (const std::string& subject : {query_subject("pem"), cutoff_subject("pem")})
        (void)shard().handle_broker_message({subject, text}, 1.0, replies, &why);
    AddressedReplies none;
    (void)aggregator().lockstep_reference(0, 0.5, 2.0, none);
    aggregator().tick(100.0);
    shard().tick(100.0);
    // What they would send stays bounded across inputs.
    (void)aggregator().take_published();
    (void)aggregator().take_broker_messages();
    (void)shard().take_broker_messages();
    return 0;
}
