// SPDX-License-Identifier: MIT
#include "packetgrid/grid/grid_bookkeeping.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"

namespace packetgrid::grid {

namespace {

// Every machine names a generator of the case and has valid parameters; every in-service
// generator that is not renewable is a machine.
void check_machines(const Case& c, const std::vector<MachineSpec>& machines) {
    std::vector<bool> covered(c.generators.size(), false);
    for (const MachineSpec& s : machines) {
        if (s.generator < 0 || s.generator >= static_cast<int>(c.generators.size()))
            throw core::ConfigError(fmt::format("grid: machine row {} is not a generator of {}",
                                                s.generator + 1, c.source.string()));
        const Generator& g = c.generators[static_cast<std::size_t>(s.generator)];
        core::require_valid(s.params, fmt::format("grid: machine '{}'", g.name).c_str());
        covered[static_cast<std::size_t>(s.generator)] = true;
    }
    for (std::size_t i = 0; i < c.generators.size(); ++i) {
        const Generator& g = c.generators[i];
        if (g.in_service && !g.is_renewable() && !covered[i])
            throw core::ConfigError(fmt::format(
                "{}: generator '{}' (row {}) is neither renewable nor a machine of the grid",
                c.where(g.line), g.name, i + 1));
    }
}

}  // namespace

GridBookkeeping::GridBookkeeping(const Case& c, const std::vector<MachineSpec>& machines)
    : bus_count_(c.buses.size()) {
    check_machines(c, machines);
    for (const Bus& b : c.buses) area_numbers_.push_back(b.area);
    std::sort(area_numbers_.begin(), area_numbers_.end());
    area_numbers_.erase(std::unique(area_numbers_.begin(), area_numbers_.end()),
                        area_numbers_.end());
    for (const Bus& b : c.buses) bus_area_.push_back(area_index(b.area));
    for (const MachineSpec& s : machines) {
        generator_of_.push_back(s.generator);
        const Generator& g = c.generators[static_cast<std::size_t>(s.generator)];
        machine_area_.push_back(bus_area(c.bus_index(g.bus)));
    }
    ties_.resize(area_numbers_.size());
    for (std::size_t l = 0; l < c.branches.size(); ++l) {
        const Branch& br = c.branches[l];
        const int af = bus_area(c.bus_index(br.f_bus)), at = bus_area(c.bus_index(br.t_bus));
        if (af == at) continue;
        ties_[static_cast<std::size_t>(af)].push_back({static_cast<int>(l), 1.0});
        ties_[static_cast<std::size_t>(at)].push_back({static_cast<int>(l), -1.0});
    }
    tie_schedule_mw_.assign(area_numbers_.size(), 0.0);
}

int GridBookkeeping::area_index(int number) const {
    const auto it = std::lower_bound(area_numbers_.begin(), area_numbers_.end(), number);
    return it != area_numbers_.end() && *it == number ? static_cast<int>(it - area_numbers_.begin())
                                                      : -1;
}

double GridBookkeeping::area_load_mw(const Case& c, int area) const {
    double load = 0.0;
    for (std::size_t b = 0; b < c.buses.size(); ++b)
        if (bus_area_[b] == area) load += c.buses[b].pd_mw;
    return load;
}

int GridBookkeeping::add_injection(const Case& c, const std::vector<int>& bus_numbers) {
    if (bus_numbers.empty()) throw core::ConfigError("grid: an injection needs at least one bus");
    const double share = 1.0 / static_cast<double>(bus_numbers.size());
    std::vector<std::pair<int, double>> shares;
    Eigen::VectorXd shape = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(bus_count_));
    for (int number : bus_numbers) {
        const int row = c.bus_index(number);
        if (row < 0)
            throw core::ConfigError(
                fmt::format("grid: bus {} does not exist in {}", number, c.source.string()));
        shares.emplace_back(row, share);
        shape[row] += share;
    }
    injection_shares_.push_back(std::move(shares));
    injection_shape_.push_back(std::move(shape));
    injection_mw_.push_back(0.0);
    return static_cast<int>(injection_mw_.size()) - 1;
}

bool GridBookkeeping::set_injection_mw(int handle, double p_mw) {
    double& v = injection_mw_[static_cast<std::size_t>(handle)];
    if (v == p_mw) return false;
    v = p_mw;
    return true;
}

std::vector<double> GridBookkeeping::injection_per_bus_mw() const {
    std::vector<double> injection(bus_count_, 0.0);
    for (std::size_t h = 0; h < injection_shares_.size(); ++h)
        for (auto [row, share] : injection_shares_[h])
            injection[static_cast<std::size_t>(row)] += share * injection_mw_[h];
    return injection;
}

void GridBookkeeping::add_injections_pu(Eigen::VectorXd& p, double base_mva) const {
    for (std::size_t h = 0; h < injection_shape_.size(); ++h)
        p += injection_shape_[h] * (injection_mw_[h] / base_mva);
}

void GridBookkeeping::take_injections_from_loads(Case& c) const {
    for (std::size_t h = 0; h < injection_shape_.size(); ++h)
        for (std::size_t b = 0; b < c.buses.size(); ++b)
            c.buses[b].pd_mw -=
                injection_mw_[h] * injection_shape_[h][static_cast<Eigen::Index>(b)];
}

std::vector<double> share_load_step(Case& c, const std::vector<int>& bus_rows, double delta_mw) {
    double total = 0.0;
    for (int b : bus_rows) total += c.buses[static_cast<std::size_t>(b)].pd_mw;
    std::vector<double> parts;
    for (int b : bus_rows) {
        Bus& bus = c.buses[static_cast<std::size_t>(b)];
        const double share =
            total > 0.0 ? bus.pd_mw / total : 1.0 / static_cast<double>(bus_rows.size());
        parts.push_back(share * delta_mw);
        bus.pd_mw += parts.back();
    }
    return parts;
}

}  // namespace packetgrid::grid
