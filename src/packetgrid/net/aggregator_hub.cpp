// SPDX-License-Identifier: MIT
#include "packetgrid/net/aggregator_hub.hpp"

#include "packetgrid/core/options.hpp"
#include "packetgrid/net/detail/aggregator_policy.hpp"

namespace packetgrid::net {

struct AggregatorHub::Impl {
    detail::HubCore hub;
    ShardPlace place;
    detail::AggregatorPolicy policy;
    Impl(const HubOptions& o, int shards)
        : hub(o),
          place(core::require_valid(ShardPlace{0, shards}, "aggregator")),
          policy(shards, o.report_deadline_s) {}
    bool report(const BrokerSubject& subject, const BrokerMessage& m, double t_s, std::string* why);
    bool entries(const BrokerSubject& subject,
                 const BrokerMessage& m,
                 double t_s,
                 std::string* why);
};

AggregatorHub::AggregatorHub(const HubOptions& options, int shards)
    : impl_(std::make_unique<Impl>(options, shards)) {}

AggregatorHub::~AggregatorHub() = default;

const HubOptions& AggregatorHub::options() const {
    return impl_->hub.options;
}

ShardPlace AggregatorHub::place() const {
    return impl_->place;
}

HubState AggregatorHub::state(double t_s) const {
    return impl_->policy.state(impl_->hub, t_s);
}

const HubCounters& AggregatorHub::counters() const {
    return impl_->hub.counters;
}

HubLatencies AggregatorHub::latencies() const {
    return {{}, impl_->policy.step_completion_ms()};
}

bool AggregatorHub::reference(std::int64_t step, double p_ref_mw, double t_s, Replies&) {
    return impl_->policy.reference(impl_->hub, step, p_ref_mw, t_s);
}

std::vector<PublishedState> AggregatorHub::take_published() {
    std::vector<PublishedState> out;
    out.swap(impl_->hub.published);
    return out;
}

std::vector<std::string> AggregatorHub::subscriptions() const {
    return {shard_wildcard(options().vpp)};
}

namespace {
// Counts a shard message's outcome; true unless it was refused.
bool counted(HubCounters& k, ShardReports::Outcome o, std::string* why) {
    switch (o) {
        case ShardReports::Outcome::kAccepted:
            return true;
        case ShardReports::Outcome::kDuplicate:
            ++k.broker_duplicates;
            return true;
        case ShardReports::Outcome::kLate:
            ++k.broker_late;
            return true;
        case ShardReports::Outcome::kRefused:
            *why = "a shard index or count that is not this VPP's, or a step not asked for";
            return false;
        case ShardReports::Outcome::kAhead:
            *why = "a report for a step past the open one and the next";
            return false;
    }
    return false;
}
}  // namespace

bool AggregatorHub::Impl::report(const BrokerSubject& subject,
                                 const BrokerMessage& m,
                                 double t_s,
                                 std::string* why) {
    ShardReport r;
    if (!parse_shard_report(m.payload, &r, why)) return false;
    if (r.vpp != hub.options.vpp || r.shard != subject.shard)
        return *why = "a report on another VPP's or shard's subject", false;
    return counted(hub.counters, policy.report(hub, r, t_s), why);
}

bool AggregatorHub::Impl::entries(const BrokerSubject& subject,
                                  const BrokerMessage& m,
                                  double t_s,
                                  std::string* why) {
    BucketEntries e;
    if (!parse_bucket_entries(m.payload, &e, why)) return false;
    if (e.vpp != hub.options.vpp || e.shard != subject.shard)
        return *why = "entries on another VPP's or shard's subject", false;
    return counted(hub.counters, policy.entries(hub, e, t_s), why);
}

bool AggregatorHub::broker_message(
    const BrokerSubject& subject, const BrokerMessage& m, double t_s, Replies&, std::string* why) {
    Impl& im = *impl_;
    ++im.hub.counters.broker_messages;
    bool ok = false;
    if (subject.kind == BrokerSubject::Kind::kShardReport)
        ok = im.report(subject, m, t_s, why);
    else if (subject.kind == BrokerSubject::Kind::kShardEntries)
        ok = im.entries(subject, m, t_s, why);
    else if (subject.kind == BrokerSubject::Kind::kShardOnline)
        return true;  // for the shard's MQTT devices (its subjects are the aggregator's to read)
    else
        *why = "a subject the aggregator does not take";
    if (!ok) ++im.hub.counters.broker_refused;
    return ok;
}

std::vector<BrokerMessage> AggregatorHub::take_broker_messages() {
    return impl_->policy.take_outbox();
}

void AggregatorHub::tick(double t_s, Replies&) {
    impl_->policy.tick(impl_->hub, t_s);
}

void AggregatorHub::warm_start(const pem::Coordinator& coordinator) {
    impl_->hub.coordinator = coordinator;
}

}  // namespace packetgrid::net
