// SPDX-License-Identifier: MIT
#include "packetgrid/phasor/detail/network.hpp"

#include "packetgrid/grid/power_flow.hpp"

namespace packetgrid::phasor::detail {

Network::Network(const grid::Case& c) : c_(c), in_service_(c.branches.size()) {
    for (std::size_t l = 0; l < c.branches.size(); ++l) in_service_[l] = c.branches[l].in_service;
    rebuild(std::vector<Complex>(c.buses.size(), 0.0));
}

void Network::rebuild(const std::vector<Complex>& extra) {
    const auto nb = static_cast<Eigen::Index>(c_.buses.size());
    std::vector<Eigen::Triplet<Complex>> t;
    t.reserve(4 * c_.branches.size() + c_.buses.size());
    for (std::size_t i = 0; i < c_.buses.size(); ++i) {
        const grid::Bus& b = c_.buses[i];
        const auto k = static_cast<int>(i);
        t.emplace_back(k, k, Complex(b.gs_mw, b.bs_mvar) / c_.base_mva + extra[i]);
    }
    for (std::size_t l = 0; l < c_.branches.size(); ++l) {
        const grid::Branch& br = c_.branches[l];
        const int f = c_.bus_index(br.f_bus), to = c_.bus_index(br.t_bus);
        const grid::BranchAdmittance tp =
            in_service_[l] ? grid::branch_admittance(br) : grid::BranchAdmittance{};
        t.emplace_back(f, f, tp.yff);
        t.emplace_back(f, to, tp.yft);
        t.emplace_back(to, f, tp.ytf);
        t.emplace_back(to, to, tp.ytt);
    }
    y_.resize(nb, nb);
    y_.setFromTriplets(t.begin(), t.end());
}

Complex Network::branch_flow(int branch, Complex vf, Complex vt) const {
    const auto l = static_cast<std::size_t>(branch);
    if (!in_service_[l]) return 0.0;
    const grid::BranchAdmittance tp = grid::branch_admittance(c_.branches[l]);
    return vf * std::conj(tp.yff * vf + tp.yft * vt);
}

}  // namespace packetgrid::phasor::detail
