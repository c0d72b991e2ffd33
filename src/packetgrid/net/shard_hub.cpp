// SPDX-License-Identifier: MIT
#include "packetgrid/net/shard_hub.hpp"

#include "packetgrid/core/options.hpp"
#include "packetgrid/net/detail/shard_steps.hpp"

namespace packetgrid::net {

struct ShardHub::Impl {
    ShardPlace place;
    detail::Registry reg;
    detail::ShardSteps steps;
    detail::LockstepPolicy policy;
    detail::DeviceIntake intake{reg, policy};
    Impl(const HubOptions& o, ShardPlace p)
        : place(core::require_valid(p, "vpp server shard")),
          reg(o),
          steps(place),
          policy(steps, o.report_deadline_s, &place) {
        steps.attach(policy);
    }
    bool query(const BrokerMessage& m, double t_s, std::string* why);
    bool cutoff(const BrokerMessage& m, double t_s, Replies& out, std::string* why);
};

ShardHub::ShardHub(const HubOptions& options, ShardPlace place)
    : ShardHub(std::make_unique<Impl>(options, place)) {}

// The base refers to the registry and intake the Impl holds on the heap.
ShardHub::ShardHub(std::unique_ptr<Impl> impl)
    : DeviceHubBase(impl->reg, impl->intake), impl_(std::move(impl)) {}

ShardHub::~ShardHub() = default;

ShardPlace ShardHub::place() const {
    return impl_->place;
}

HubLatencies ShardHub::latencies() const {
    return {impl_->policy.latency_ms(), {}};
}

std::vector<std::string> ShardHub::subscriptions() const {
    return {query_subject(options().vpp), cutoff_subject(options().vpp)};
}

bool ShardHub::Impl::query(const BrokerMessage& m, double t_s, std::string* why) {
    CutoffQuery q;
    if (!parse_cutoff_query(m.payload, &q, why)) return false;
    if (q.vpp != reg.options.vpp) return *why = "a query for another VPP", false;
    return steps.query(reg, q, t_s, why);
}

bool ShardHub::Impl::cutoff(const BrokerMessage& m, double t_s, Replies& out, std::string* why) {
    CutoffDecision d;
    if (!parse_cutoff_decision(m.payload, &d, why)) return false;
    if (d.vpp != reg.options.vpp) return *why = "a cutoff for another VPP", false;
    return steps.cutoff(reg, d, t_s, out, why);
}

bool ShardHub::broker_message(const BrokerSubject& subject,
                              const BrokerMessage& m,
                              double t_s,
                              Replies& out,
                              std::string* why) {
    Impl& im = *impl_;
    ++im.reg.counters.broker_messages;
    bool ok = false;
    if (subject.kind == BrokerSubject::Kind::kQuery)
        ok = im.query(m, t_s, why);
    else if (subject.kind == BrokerSubject::Kind::kCutoff)
        ok = im.cutoff(m, t_s, out, why);
    else
        *why = "a subject a shard does not take";
    if (!ok) ++im.reg.counters.broker_refused;
    return ok;
}

std::vector<BrokerMessage> ShardHub::take_broker_messages() {
    return impl_->steps.take_outbox();
}

void ShardHub::tick(double t_s, Replies& out) {
    impl_->steps.resend(t_s);
    impl_->policy.tick(impl_->reg, t_s, out);
}

}  // namespace packetgrid::net
