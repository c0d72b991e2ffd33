// SPDX-License-Identifier: MIT
// The VPP server's side of the broker in the sharded layout (docs/scale-out.md): the
// connection, the subscriptions of its hubs, and the reader that hands each message to the
// network thread, where the hubs live.
#include <fmt/format.h>

#include <cstdio>

#include "packetgrid/net/detail/server_core.hpp"
#include "packetgrid/net/mqtt_client.hpp"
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

// `pg.v1.<vpp>.dev.<shard>.<client>.up`: a device link's frames through the broker.
bool is_device_up(std::string_view subject) {
    return subject.ends_with(".up") && subject.find(".dev.") != std::string_view::npos;
}

// What a device link through the broker is to the hubs: a session whose replies are
// published on its down subject.
class BrokerSession final : public Session {
  public:
    BrokerSession(NatsConnection& broker, std::string down)
        : broker_(broker), down_(std::move(down)) {}
    void send_now(std::string frame, bool /*then_close*/) override {
        broker_.publish(down_, frame);
    }
    void close() override {}
    std::size_t queued_bytes() const override { return 0; }  // the broker client queues

  private:
    NatsConnection& broker_;
    std::string down_;
};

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
            if (options.devices_over_broker)
                broker->subscribe(fmt::format("pg.v1.{}.dev.{}.*.up", vpp, h->options().shard));
        }
    }
    // The subscriptions are in place at the broker before anyone is told the server is up.
    broker->flush(o.connect_timeout_s);
    // Device links through the broker outlive a shard: those still open from before it
    // (re)started hear that it forgot them.
    if (options.devices_over_broker) {
        for (const auto& h : hubs)
            broker->publish(
                shard_online_subject(h->options().vpp, h->options().shard),
                fmt::format(R"({{"type":"shard_online","shard":{}}})", h->options().shard));
        broker->flush(o.connect_timeout_s);
    }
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

void ServerCore::on_broker_device_frame(const BrokerMessage& m) {
    auto it = broker_links.find(m.subject);
    if (it == broker_links.end()) {
        BrokerLink link;
        link.id = next_id++;
        link.session = std::make_shared<BrokerSession>(
            *broker, m.subject.substr(0, m.subject.size() - 2) + "down");
        sessions[link.id] = link.session;
        ++counters.broker_device_links;
        it = broker_links.emplace(m.subject, std::move(link)).first;
    }
    BrokerLink& link = it->second;
    ++counters.frames;
    const DeviceFrameResult out =
        on_device_frame(link.id, m.payload, true, &link.hub, &link.authenticated);
    try {
        if (!out.reply.empty()) deliver(link.session, out.reply, out.durable, false);
    } catch (const BrokerError& e) {
        return fail(e.what());
    }
    if (out.close) {  // a stranger: forgotten, as a closed connection is
        const ConnectionId id = link.id;
        broker_links.erase(it);
        connection_closed(id);
        return;
    }
    publish();
}

void ServerCore::on_broker_message(const BrokerMessage& m) {
    if (options.devices_over_broker && is_device_up(m.subject)) return on_broker_device_frame(m);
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
