// SPDX-License-Identifier: MIT
#include "packetgrid/sim/detail/vpp_port.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::sim::detail {

VppPort::VppPort(const VppSpec& spec,
                 std::unique_ptr<pem::Vpp> vpp,
                 std::uint64_t seed,
                 core::SimTime tick)
    : spec_(&spec),
      vpp_(std::move(vpp)),
      signal_(spec.reference, seed),
      metrics_(vpp_->devices(), vpp_->period_s()) {
    const double period_s = vpp_->period_s();
    period_ticks_ = core::steps_per(core::SimTime::from_seconds(period_s), tick);
    if (period_ticks_ <= 0)
        throw core::ConfigError(
            fmt::format("vpp '{}': its period {} s is not a whole number of steps of {} s",
                        spec.name, period_s, tick.seconds()));
}

control::ParticipantState VppPort::agc_state() const {
    const auto& r = report();
    control::ParticipantState s;
    // Ramp from what it delivers: a saturated VPP's power has already dropped, whatever it
    // was asked for.
    s.previous_mw = -r.p_mw;
    s.lower_mw = -r.p_ch_max_mw;
    s.upper_mw = r.p_dis_max_mw;
    s.ramp_mw_per_s = std::max(r.ramp_ch_mw_per_s, r.ramp_dis_mw_per_s);
    return s;
}

control::MpcVppState VppPort::mpc_state(double fleet_limit_fraction) const {
    const auto& r = report();
    control::MpcVppState st;
    st.e_mwh = r.e_mwh;
    st.e_min_mwh = 0.0;
    st.e_max_mwh = r.e_capacity_mwh;
    st.p_mw = r.p_mw;
    const double margin = spec_->kind == VppKind::kFleet ? fleet_limit_fraction : 1.0;
    st.p_ch_max_mw = margin * r.p_ch_max_mw;
    st.p_dis_max_mw = margin * r.p_dis_max_mw;
    st.ramp_ch_mw_per_s = r.ramp_ch_mw_per_s;
    st.ramp_dis_mw_per_s = r.ramp_dis_mw_per_s;
    return st;
}

control::MpcVpp VppPort::mpc_vpp(const grid::Case& c) const {
    control::MpcVpp d;
    d.name = spec_->name;
    for (int bus : spec_->buses) d.buses.push_back(c.bus_index(bus));
    if (spec_->kind == VppKind::kBattery) {
        d.eta_ch = spec_->battery.eta_ch;
        d.eta_dis = spec_->battery.eta_dis;
        d.rating_mw = spec_->battery.power_mw;
    } else {
        d.rating_mw = spec_->vpp.offer_mw;
    }
    return d;
}

void VppPort::add_baseline(Eigen::VectorXd& inj, const grid::Case& c) const {
    const double p_base_mw = report().p_base_mw;
    for (int bus : spec_->buses)
        inj[c.bus_index(bus)] -= p_base_mw / static_cast<double>(spec_->buses.size());
}

void VppPort::connect(grid::GridModel& g) {
    injection_ = g.add_injection(spec_->buses);
}

void VppPort::burn_in(grid::GridModel* g,
                      bool progress,
                      const std::string& run_name,
                      const std::atomic<bool>* stop) {
    if (progress && vpp_->devices() > 1)
        fmt::print(stderr, "[{}] burn-in of vpp '{}': {} devices, {:.1f} h\n", run_name,
                   spec_->name, vpp_->devices(), spec_->vpp.fleet.burn_in_h);
    try {
        vpp_->burn_in(stop);
    } catch (const core::Interrupted&) {
        throw core::Interrupted(run_name + ": run interrupted; no outputs written");
    }
    if (auto c = vpp_->classes(); c && DeviceClassMetrics::wanted(*c)) {
        class_metrics_.emplace(*c);
        classes_ = std::move(c);
    }
    if (g) g->set_injection_mw(injection_, -report().p_total_mw);
}

void VppPort::step(double t_s, grid::GridModel* g) {
    const double ref = g ? p_ref_mw_ : signal_.at(t_s);
    const auto& r = vpp_->step(ref);
    metrics_.add(r, t_s + vpp_->period_s());
    if (class_metrics_) {
        classes_ = vpp_->classes();
        class_metrics_->add(*classes_);
    }
    if (g) g->set_injection_mw(injection_, -r.p_total_mw);
}

}  // namespace packetgrid::sim::detail
