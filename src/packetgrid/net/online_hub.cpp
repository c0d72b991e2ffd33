// SPDX-License-Identifier: MIT
#include "packetgrid/net/online_hub.hpp"

#include "packetgrid/net/detail/online_policy.hpp"

namespace packetgrid::net {

struct OnlineHub::Impl {
    detail::Registry reg;
    detail::OnlinePolicy policy;
    detail::DeviceIntake intake{reg, policy};
    explicit Impl(const HubOptions& o) : reg(o), policy(o.report_deadline_s) {}
};

OnlineHub::OnlineHub(const HubOptions& options) : OnlineHub(std::make_unique<Impl>(options)) {}

// The base refers to the registry and intake the Impl holds on the heap: they stay put when
// the pointer moves into impl_.
OnlineHub::OnlineHub(std::unique_ptr<Impl> impl)
    : DeviceHubBase(impl->reg, impl->intake), impl_(std::move(impl)) {
    begin_period(0.0);
}

OnlineHub::~OnlineHub() = default;

bool OnlineHub::reference(std::int64_t, double p_ref_mw, double, Replies&) {
    impl_->policy.set_reference(p_ref_mw);
    return true;
}

std::vector<PublishedState> OnlineHub::take_published() {
    std::vector<PublishedState> out;
    out.swap(impl_->reg.published);
    return out;
}

void OnlineHub::begin_period(double t_s) {
    impl_->reg.expire_packets(t_s);
    impl_->policy.begin_period(impl_->reg, t_s);
}

void OnlineHub::restore(const DurableHub& saved, double t_s) {
    DeviceHubBase::restore(saved, t_s);
    impl_->policy.set_reference(saved.p_ref_mw);
}

}  // namespace packetgrid::net
