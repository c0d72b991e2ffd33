// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/broker_channel.hpp"

#include <fmt/format.h>

#include <cstdio>

#include "packetgrid/net/broker_subjects.hpp"

namespace packetgrid::net::detail {

// A device link through the broker as the devices' channel sees it: a session whose frames
// are published on the link's down subject. Closing it only marks it: the channel forgets
// the link once the frame being handled is done, or, for a close that comes later (a reply
// the durable state held), when `closing` runs.
class BrokerChannel::LinkSession final : public Session {
  public:
    LinkSession(NatsConnection& broker,
                std::string down,
                SessionId id,
                std::function<void(SessionId)> closing)
        : broker_(broker), down_(std::move(down)), id_(id), closing_(std::move(closing)) {}
    SessionId id() const override { return id_; }
    void send_now(std::string frame, bool then_close) override {
        broker_.publish(down_, frame);
        if (then_close) close();
    }
    void close() override {
        if (closed_) return;
        closed_ = true;
        closing_(id_);
    }
    void close_too_big(const char*) override { close(); }
    std::size_t queued_bytes() const override { return 0; }  // the broker client queues
    bool closed() const { return closed_; }

  private:
    NatsConnection& broker_;
    std::string down_;
    SessionId id_;
    std::function<void(SessionId)> closing_;
    bool closed_ = false;
};

BrokerChannel::BrokerChannel(BrokerChannelParts parts) : parts_(std::move(parts)) {}

BrokerChannel::~BrokerChannel() {
    close();
}

void BrokerChannel::open() {
    NatsOptions o = parts_.nats;
    const Hub& first = *parts_.hubs->front().hub;
    o.name = first.role() == HubRole::kAggregator
                 ? fmt::format("packetgrid aggregator of {}", first.vpp())
                 : fmt::format("packetgrid shard {}/{} of {}", first.place().shard,
                               first.place().shards, first.vpp());
    broker_ = std::make_unique<NatsConnection>(o);
    for (const auto& h : *parts_.hubs) {
        for (const std::string& subject : h.broker->subscriptions()) broker_->subscribe(subject);
        if (parts_.devices) broker_->subscribe(device_up_wildcard(h.vpp(), h.hub->place().shard));
    }
    // The subscriptions are in place at the broker before anyone is told the server is up.
    broker_->flush(o.connect_timeout_s);
    // Device links through the broker outlive a shard: those still open from before it
    // (re)started hear that it forgot them.
    if (parts_.devices) {
        for (const auto& h : *parts_.hubs) {
            const int shard = h.hub->place().shard;
            broker_->publish(shard_online_subject(h.vpp(), shard),
                             fmt::format(R"({{"type":"shard_online","shard":{}}})", shard));
        }
        broker_->flush(o.connect_timeout_s);
    }
    reader_ = std::thread([this] {
        BrokerMessage m;
        while (!stop_.load()) {
            if (!broker_->wait(&m, 0.1)) continue;
            asio::post(*parts_.ioc, [this, m = std::move(m)] { on_message(m); });
        }
    });
}

void BrokerChannel::close() {
    stop_ = true;
    if (reader_.joinable()) reader_.join();
}

void BrokerChannel::on_device_frame(const BrokerMessage& m) {
    auto it = links_.find(m.subject);
    if (it == links_.end()) {
        Link link;
        // A close after this frame is handled (the durable state held the reply) forgets
        // the link then: a stranger's subjects never pile up.
        auto closing = [this, subject = m.subject](SessionId id) {
            asio::post(*parts_.ioc, [this, subject, id] { forget(subject, id); });
        };
        link.session = std::make_shared<LinkSession>(*broker_, device_down_subject(m.subject),
                                                     parts_.next_session_id(), closing);
        link.peer = parts_.devices->make_peer();
        link.peer->opened(link.session);
        ++counters_.device_links;
        it = links_.emplace(m.subject, std::move(link)).first;
    }
    ++counters_.device_frames;
    Link& link = it->second;
    link.peer->frame(*link.session, m.payload);
    if (static_cast<const LinkSession&>(*link.session).closed())
        // A stranger (or a revoked device): forgotten, as a closed connection is.
        forget(m.subject, link.session->id());
}

void BrokerChannel::forget(const std::string& subject, SessionId id) {
    const auto it = links_.find(subject);
    // Already forgotten, or the subject's link is a newer one.
    if (it == links_.end() || it->second.session->id() != id) return;
    const std::unique_ptr<Peer> peer = std::move(it->second.peer);
    links_.erase(it);
    peer->closed(id);
}

void BrokerChannel::on_message(const BrokerMessage& m) {
    try {
        const BrokerSubject subject = parse_broker_subject(m.subject);
        if (parts_.devices && subject.kind == BrokerSubject::Kind::kDeviceUp) {
            on_device_frame(m);
            return parts_.after_input();
        }
        const int k =
            subject.kind == BrokerSubject::Kind::kOther ? -1 : hub_index(*parts_.hubs, subject.vpp);
        if (k < 0) {
            ++counters_.unrouted;
            return;
        }
        Replies replies;
        std::string why;
        BrokerPeer& hub = *(*parts_.hubs)[static_cast<std::size_t>(k)].broker;
        if (!hub.broker_message(subject, m, parts_.clock->now_s(), replies, &why) &&
            refusals_logged_++ % 100 == 0)
            // The first, then one in a hundred: a broken peer would flood the log.
            std::fprintf(stderr, "vpp-server: broker message on %s refused (%s); %lld so far\n",
                         m.subject.c_str(), why.c_str(), static_cast<long long>(refusals_logged_));
        parts_.dispatch(replies);
        parts_.after_input();
    } catch (const BrokerError& e) {
        parts_.fail(e.what());
    }
}

void BrokerChannel::drain() {
    if (!broker_) return;
    try {
        for (auto& h : *parts_.hubs)
            for (const auto& m : h.broker->take_broker_messages())
                broker_->publish(m.subject, m.payload);
    } catch (const BrokerError& e) {
        // A shard or an aggregator cut off from the broker cannot take part in a step.
        parts_.fail(e.what());
    }
}

void BrokerChannel::describe(nlohmann::ordered_json& out) const {
    if (!broker_) return;
    const BrokerCounters b = broker_->counters();
    out = {{"url", broker_->url()},        {"connected", broker_->connected()},
           {"messages_in", b.messages_in}, {"messages_out", b.messages_out},
           {"bytes_in", b.bytes_in},       {"bytes_out", b.bytes_out},
           {"reconnects", b.reconnects}};
}

}  // namespace packetgrid::net::detail
