// SPDX-License-Identifier: MIT
#include "packetgrid/net/lockstep_hub.hpp"

#include "packetgrid/net/detail/lockstep_policy.hpp"

namespace packetgrid::net {

namespace {

// A whole hub's closed step: its report, for the grid side.
class PublishedSteps final : public detail::StepSink {
  public:
    void attach(const detail::LockstepPolicy& policy) { policy_ = &policy; }
    void step_closed(detail::Registry& reg,
                     std::int64_t step,
                     const detail::HubSums& sums,
                     std::vector<detail::PendingRequest>&,
                     double) override {
        if (reg.has_before) reg.publish(step, policy_->period(), stats_of(sums), sums.missing);
    }

  private:
    const detail::LockstepPolicy* policy_ = nullptr;
};

}  // namespace

struct LockstepHub::Impl {
    detail::Registry reg;
    PublishedSteps steps;
    detail::LockstepPolicy policy;
    detail::DeviceIntake intake{reg, policy};
    explicit Impl(const HubOptions& o) : reg(o), policy(steps, o.report_deadline_s, nullptr) {
        steps.attach(policy);
    }
};

LockstepHub::LockstepHub(const HubOptions& options)
    : LockstepHub(std::make_unique<Impl>(options)) {}

// The base refers to the registry and intake the Impl holds on the heap.
LockstepHub::LockstepHub(std::unique_ptr<Impl> impl)
    : DeviceHubBase(impl->reg, impl->intake), impl_(std::move(impl)) {}

LockstepHub::~LockstepHub() = default;

HubLatencies LockstepHub::latencies() const {
    return {impl_->policy.latency_ms(), {}};
}

bool LockstepHub::reference(std::int64_t step, double p_ref_mw, double t_s, Replies& out) {
    return impl_->policy.reference(impl_->reg, step, p_ref_mw, t_s, out);
}

std::vector<PublishedState> LockstepHub::take_published() {
    std::vector<PublishedState> out;
    out.swap(impl_->reg.published);
    return out;
}

void LockstepHub::tick(double t_s, Replies& out) {
    impl_->policy.tick(impl_->reg, t_s, out);
}

void LockstepHub::warm_start(const pem::Coordinator& coordinator) {
    impl_->reg.coordinator = coordinator;
}

}  // namespace packetgrid::net
