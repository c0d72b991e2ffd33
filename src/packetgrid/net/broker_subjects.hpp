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

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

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

/// What one identity on the broker may do: the subjects (NATS wildcards allowed) it may
/// publish on and subscribe to. The broker enforces them, so that a subject names who sent
/// a message: only shard i can publish `shard.<i>.*`, only the aggregator `agg.*`, only a
/// device its own link's `up` (docs/security.md, "The broker").
struct BrokerPermissions {
    std::vector<std::string> publish, subscribe;
};
/// Shard `shard` of each of `vpps`: its reports and entries, its devices' replies; the
/// aggregator's queries and cutoffs, its devices' frames.
BrokerPermissions shard_permissions(const std::vector<std::string>& vpps, int shard);
/// The aggregator of each of `vpps`: its queries and cutoffs; every shard's messages.
BrokerPermissions aggregator_permissions(const std::vector<std::string>& vpps);
/// A device enrolled in shard `shard` of `vpp`, over MQTT: the two links named after it
/// (`d<device>`, a link of its own, and `l<device>`, a link it carries for others whose
/// hellos hold their own tokens) and its shard's online topic. Nothing of another device.
BrokerPermissions device_permissions(const std::string& vpp, int shard, std::uint32_t device);
/// The link names a device may use (what device_permissions allows).
std::string device_link_client(std::uint32_t device);
std::string carried_link_client(std::uint32_t first_device);

/// One token of a subject, as ours are made: 1-64 letters, digits, '_' or '-' (no dot,
/// wildcard or space).
bool is_subject_token(std::string_view s);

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
