// SPDX-License-Identifier: MIT
#pragma once
// Every NATS subject and MQTT topic of a sharded VPP, built and read here and nowhere else
// (docs/scale-out.md, "Subjects and messages"). All start with `pg.v1.<vpp>.`:
//
//   shard.<i>.report, shard.<i>.entries   a shard's step report and bucket entries
//   agg.query, agg.cutoff                 the aggregator's query and decision
//   dev.<i>.<client>.up, .down            a device link through the broker (MQTT)
//   shard.<i>.online                      a shard with MQTT devices has (re)started
//
// NATS's MQTT listener maps a topic's '/' to '.', so the MQTT topic `pg/v1/pem/dev/0/l7/up`
// is the subject `pg.v1.pem.dev.0.l7.up`.

#include <string>
#include <string_view>

namespace packetgrid::net {

std::string shard_report_subject(const std::string& vpp, int shard);
std::string shard_entries_subject(const std::string& vpp, int shard);
std::string query_subject(const std::string& vpp);
std::string cutoff_subject(const std::string& vpp);
/// Everything the aggregator of `vpp` listens to (`pg.v1.<vpp>.shard.>`).
std::string shard_wildcard(const std::string& vpp);

/// The topics of one device link through the broker: the shard it is enrolled in reads `up`
/// and answers on `down`. `client` is the device's id for a device of its own, or a name for
/// a link that batches many (a token: letters, digits, '_', '-').
std::string device_up_topic(const std::string& vpp, int shard, const std::string& client);
std::string device_down_topic(const std::string& vpp, int shard, const std::string& client);
/// The subject the broker's MQTT listener maps `device_up_topic` to (what a NATS client
/// publishes a link's frames on).
std::string device_up_subject(const std::string& vpp, int shard, const std::string& client);
/// What a shard subscribes to for its devices' links: every `up` subject of its own.
std::string device_up_wildcard(const std::string& vpp, int shard);
/// The subject a link's replies go to, given the subject its frames came on.
std::string device_down_subject(std::string_view up_subject);
/// Where a shard that serves devices through the broker says it has (re)started, once its
/// subscriptions are in place: a link that hears it knows the shard forgot it.
std::string shard_online_topic(const std::string& vpp, int shard);
std::string shard_online_subject(const std::string& vpp, int shard);

/// A subject read back: what it is, and the VPP, shard and client it names.
struct BrokerSubject {
    enum class Kind {
        kOther,  ///< not one of ours (or malformed)
        kShardReport,
        kShardEntries,
        kQuery,
        kCutoff,
        kDeviceUp,
        kDeviceDown,
        kShardOnline,
    };
    Kind kind = Kind::kOther;
    std::string vpp;
    int shard = -1;      ///< the kinds that name one
    std::string client;  ///< kDeviceUp, kDeviceDown
};
/// Reads a subject strictly: a token where a name goes, a shard index in [0, 1024); anything
/// else is kOther (a broker carries whatever a peer publishes).
BrokerSubject parse_broker_subject(std::string_view subject);

}  // namespace packetgrid::net
