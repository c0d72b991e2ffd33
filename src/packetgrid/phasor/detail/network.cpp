// SPDX-License-Identifier: MIT
#include "packetgrid/phasor/detail/network.hpp"

#include <numbers>

namespace packetgrid::phasor::detail {

namespace {

// The two-port of a branch in MATPOWER's model (makeYbus.m): series admittance, charging
// split between the ends, an off-nominal tap and phase shift at the from end.
struct TwoPort {
    Complex yff, yft, ytf, ytt;
};

TwoPort two_port(const grid::Branch& br) {
    const Complex ys = 1.0 / Complex(br.r_pu, br.x_pu);
    const Complex tap = std::polar(br.tap_or_one(), br.shift_deg * std::numbers::pi / 180.0);
    const Complex ytt = ys + Complex(0.0, br.b_pu / 2.0);
    return {ytt / (tap * std::conj(tap)), -ys / std::conj(tap), -ys / tap, ytt};
}

}  // namespace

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
        const TwoPort tp = in_service_[l] ? two_port(br) : TwoPort{};
        t.emplace_back(f, f, tp.yff);
        t.emplace_back(f, to, tp.yft);
        t.emplace_back(to, f, tp.ytf);
        t.emplace_back(to, to, tp.ytt);
    }
    y_.resize(nb, nb);
    y_.setFromTriplets(t.begin(), t.end());
}

Complex Network::branch_flow(int branch, const Eigen::VectorXcd& v) const {
    const auto l = static_cast<std::size_t>(branch);
    if (!in_service_[l]) return 0.0;
    const grid::Branch& br = c_.branches[l];
    const TwoPort tp = two_port(br);
    const Complex vf = v[c_.bus_index(br.f_bus)], vt = v[c_.bus_index(br.t_bus)];
    return vf * std::conj(tp.yff * vf + tp.yft * vt);
}

}  // namespace packetgrid::phasor::detail
