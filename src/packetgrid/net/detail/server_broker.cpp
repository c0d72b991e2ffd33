// SPDX-License-Identifier: MIT
// The VPP server's side of the broker in the sharded layout (docs/scale-out.md): the
// connection, the subscriptions of its hubs, and the reader that hands each message to the
// network thread, where the hubs live.
#include <fmt/format.h>

#include <cstdio>

#include "packetgrid/net/detail/server_core.hpp"
#include "packetgrid/net/shard_protocol.hpp"

namespace packetgrid::net::detail {

namespace {

// `pg.v1.<vpp>.…`: the VPP a subject is about, or "" for a subject of another shape.
std::string_view subject_vpp(std::string_view subject) {
    constexpr std::string_view kPrefix = "pg.v1.";
    if (!subject.starts_with(kPrefix)) return {};
    subject.remove_prefix(kPrefix.size());
    return subject.substr(0, subject.find('.'));
}

}  // namespace

void ServerCore::open_broker() {
    NatsOptions o = options.nats;
    const DeviceHubOptions& first = hubs.front()->options();
    o.name =
        first.role == HubRole::kAggregator
            ? fmt::format("packetgrid aggregator of {}", first.vpp)
            : fmt::format("packetgrid shard {}/{} of {}", first.shard, first.shards, first.vpp);
    broker = std::make_unique<NatsConnection>(o);
    for (const auto& h : hubs) {
        const std::string& vpp = h->options().vpp;
        if (h->options().role == HubRole::kAggregator) {
            broker->subscribe(shard_wildcard(vpp));
        } else {
            broker->subscribe(query_subject(vpp));
            broker->subscribe(cutoff_subject(vpp));
        }
    }
    // The subscriptions are in place at the broker before anyone is told the server is up.
    broker->flush(o.connect_timeout_s);
    broker_reader = std::thread([this] {
        BrokerMessage m;
        while (!broker_stop.load()) {
            if (!broker->wait(&m, 0.1)) continue;
            asio::post(ioc, [this, m = std::move(m)] { on_broker_message(m); });
        }
    });
}

void ServerCore::close_broker() {
    broker_stop = true;
    if (broker_reader.joinable()) broker_reader.join();
}

ServerCore::~ServerCore() {
    close_broker();
}

void ServerCore::on_broker_message(const BrokerMessage& m) {
    const int k = hub_index(std::string(subject_vpp(m.subject)));
    if (subject_vpp(m.subject).empty() || k < 0) {
        ++counters.broker_unrouted;
        return;
    }
    AddressedReplies replies;
    std::string why;
    if (!hubs[static_cast<std::size_t>(k)]->handle_broker_message(m, now_s(), replies, &why) &&
        broker_refusals_logged_++ % 100 == 0)
        // The first, then one in a hundred: a broken peer would flood the log.
        std::fprintf(stderr, "vpp-server: broker message on %s refused (%s); %lld so far\n",
                     m.subject.c_str(), why.c_str(),
                     static_cast<long long>(broker_refusals_logged_));
    dispatch(replies);
    publish();
}

}  // namespace packetgrid::net::detail
