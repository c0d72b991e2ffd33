// SPDX-License-Identifier: MIT
#include "packetgrid/sim/detail/agc_loop.hpp"

#include <fmt/format.h>

namespace packetgrid::sim::detail {

AgcLoop::AgcLoop(const Scenario& sc, const grid::GridModel& g, const std::vector<VppPort>& vpps)
    : period_s_(sc.agc.period_s) {
    for (std::size_t i = 0; i < sc.agc.areas.size(); ++i) {
        const auto& o = sc.agc.areas[i];
        const std::string path = fmt::format("agc.area[{}]", i);
        Area a;
        a.area = -1;
        for (int number : g.area_numbers())
            if (sc.area_name(number) == o.area) a.area = g.area_index(number);
        if (a.area < 0) sc.refuse(path, "name", core::value_text(o.area), "an area of the grid");
        a.name = o.area;
        a.options = o;
        for (std::size_t j = 0; j < o.participants.size(); ++j) {
            const std::string& unit = o.participants[j].unit;
            Unit u;
            for (int m = 0; m < g.machines(); ++m)
                if (g.machine_name(m) == unit) u.machine = m;
            for (std::size_t v = 0; v < vpps.size(); ++v)
                if (vpps[v].name() == unit) u.vpp = static_cast<int>(v);
            if (u.machine < 0 && u.vpp < 0)
                sc.refuse(fmt::format("{}.participant[{}]", path, j), "unit",
                          core::value_text(unit), "a machine of the grid or a VPP of the scenario");
            a.units.push_back(u);
        }
        a.rebuild(period_s_);
        areas_.push_back(std::move(a));
    }
}

void AgcLoop::Area::rebuild(double period_s) {
    active.clear();
    control::AreaAgcOptions o = options;
    o.participants.clear();
    for (std::size_t j = 0; j < units.size(); ++j) {
        units[j].share_mw = 0.0;
        if (residual && units[j].machine < 0) continue;
        active.push_back(j);
        o.participants.push_back(options.participants[j]);
    }
    agc = std::make_unique<control::AreaAgc>(o, period_s);
}

double AgcLoop::bias_mw_per_hz(int area) const {
    for (const auto& a : areas_)
        if (a.area == area) return a.options.bias_mw_per_hz;
    return 0.0;
}

control::ParticipantState AgcLoop::state_of(const Unit& u,
                                            const grid::GridModel& g,
                                            const std::vector<VppPort>& vpps,
                                            const MachineSetpoints& setpoints) const {
    if (u.machine < 0) return vpps[static_cast<std::size_t>(u.vpp)].agc_state();
    // A machine's range from the case's limits, its ramp from RAMP_AGC (MW/min; unlimited
    // when absent).
    control::ParticipantState s;
    s.previous_mw = u.share_mw;
    const auto& gen = g.machine_generator(u.machine);
    const double p0 = setpoints.base_mw(u.machine, g);
    s.lower_mw = gen.pmin_mw - p0;
    s.upper_mw = gen.pmax_mw - p0;
    s.ramp_mw_per_s = gen.ramp_agc_mw_per_min > 0.0 ? gen.ramp_agc_mw_per_min / 60.0 : 1e9;
    if (!g.machine_in_service(u.machine)) s.lower_mw = s.upper_mw = 0.0;
    return s;
}

void AgcLoop::cycle(double t_s,
                    grid::GridModel& g,
                    const std::vector<VppPort>& vpps,
                    MachineSetpoints& setpoints,
                    const std::function<double(int)>& ace_mw,
                    std::vector<std::optional<double>>& vpp_share_mw,
                    EventLog& log) {
    for (auto& a : areas_) {
        const auto& parts = a.agc->options().participants;
        states_.clear();
        for (std::size_t j : a.active) states_.push_back(state_of(a.units[j], g, vpps, setpoints));
        for (std::size_t k = 0; k < parts.size(); ++k)
            if (parts[k].ramp_mw_per_s > 0.0) states_[k].ramp_mw_per_s = parts[k].ramp_mw_per_s;
        limit_events_.clear();
        a.agc->update(ace_mw(a.area), states_, shares_, &limit_events_);
        for (std::size_t k = 0; k < a.active.size(); ++k) {
            Unit& u = a.units[a.active[k]];
            u.share_mw = shares_[k];
            if (u.machine >= 0)
                setpoints.apply_agc_share(u.machine, u.share_mw, g);
            else
                vpp_share_mw[static_cast<std::size_t>(u.vpp)] = u.share_mw;
        }
        for (const auto& le : limit_events_) {
            const auto& unit = parts[static_cast<std::size_t>(le.participant)].unit;
            log.add({{"t_s", t_s},
                     {"kind", le.saturated ? "agc_limit" : "agc_available"},
                     {"unit", unit},
                     {"share_mw", le.share_mw}},
                    fmt::format("t = {:.0f} s: AGC {} '{}' (share {:.1f} MW); renormalized", t_s,
                                le.saturated ? "limit reached by" : "available again:", unit,
                                le.share_mw));
        }
    }
}

bool AgcLoop::has_vpp_participant(int vpp) const {
    for (const auto& a : areas_)
        for (const auto& u : a.units)
            if (u.machine < 0 && u.vpp == vpp) return true;
    return false;
}

void AgcLoop::set_residual(int area, bool residual) {
    for (auto& a : areas_)
        if (a.area == area) {
            a.residual = residual;
            a.rebuild(period_s_);
        }
}

void AgcLoop::restart(int area) {
    for (auto& a : areas_)
        if (a.area == area) {
            a.agc->reset_integrator(0.0);
            for (auto& u : a.units) u.share_mw = 0.0;
        }
}

bool AgcLoop::set_gain(const std::string& name, double ki_per_s) {
    for (auto& a : areas_) {
        if (a.name != name) continue;
        const double z_mw = a.agc->integrator_mw();
        a.options.ki_per_s = ki_per_s;
        std::vector<double> shares;
        for (const auto& u : a.units) shares.push_back(u.share_mw);
        a.rebuild(period_s_);
        for (std::size_t j = 0; j < a.units.size(); ++j) a.units[j].share_mw = shares[j];
        a.agc->reset_integrator(z_mw);
        return true;
    }
    return false;
}

}  // namespace packetgrid::sim::detail
