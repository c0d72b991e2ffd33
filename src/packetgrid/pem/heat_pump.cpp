// SPDX-License-Identifier: MIT
#include "packetgrid/pem/heat_pump.hpp"

#include <cmath>

namespace packetgrid::pem {

namespace {
constexpr double kJPerBtu = 1055.05585;  // GridLAB-D residential.h
constexpr double kFPerK = 1.8;

// f(A) for a 2x2 A with distinct real eigenvalues l1 != l2 (Sylvester's formula):
// f(A) = (f(l1) (A - l2 I) - f(l2) (A - l1 I)) / (l1 - l2).
std::array<double, 4> matrix_function(
    const std::array<double, 4>& a, double l1, double l2, double f1, double f2) {
    const double inv = 1.0 / (l1 - l2);
    return {(f1 * (a[0] - l2) - f2 * (a[0] - l1)) * inv, (f1 - f2) * a[1] * inv,
            (f1 - f2) * a[2] * inv, (f1 * (a[3] - l2) - f2 * (a[3] - l1)) * inv};
}
}  // namespace

double btu_per_f_to_j_per_k(double c) {
    return c * kJPerBtu * kFPerK;
}

EtpPropagator::EtpPropagator(const EtpParams& p, double dt_s) {
    const double ca = p.air_capacity_j_per_k, cm = p.mass_capacity_j_per_k;
    const double ua = p.ua_w_per_k, hm = p.mass_conductance_w_per_k;
    const std::array<double, 4> a{-(ua + hm) / ca, hm / ca, hm / cm, -hm / cm};
    // The discriminant is ((a00 - a11)/2)^2 + a01 a10 with a01 a10 = H_m^2/(C_a C_m) > 0:
    // two distinct negative real eigenvalues, separated by at least 2 H_m/sqrt(C_a C_m).
    const double half_trace = 0.5 * (a[0] + a[3]);
    const double root = std::sqrt(0.25 * (a[0] - a[3]) * (a[0] - a[3]) + a[1] * a[2]);
    const double l1 = half_trace + root, l2 = half_trace - root;
    phi = matrix_function(a, l1, l2, std::exp(l1 * dt_s), std::exp(l2 * dt_s));
    // (e^(l dt) - 1)/l, with expm1 for the slow eigenvalue's small l dt.
    psi = matrix_function(a, l1, l2, std::expm1(l1 * dt_s) / l1, std::expm1(l2 * dt_s) / l2);
}

std::pair<double, double> etp_steady_state(const EtpParams& p,
                                           double outdoor_c,
                                           double q_air_w,
                                           double q_mass_w) {
    const double air = outdoor_c + (q_air_w + q_mass_w) / p.ua_w_per_k;
    return {air, air + q_mass_w / p.mass_conductance_w_per_k};
}

EtpStep advance_etp(const EtpParams& p,
                    const EtpPropagator& prop,
                    double air_c,
                    double mass_c,
                    double outdoor_c,
                    double q_air_w,
                    double q_mass_w,
                    double dt_s) {
    const auto [air_inf, mass_inf] = etp_steady_state(p, outdoor_c, q_air_w, q_mass_w);
    const double da = air_c - air_inf, dm = mass_c - mass_inf;
    EtpStep s;
    s.air_c = air_inf + prop.phi[0] * da + prop.phi[1] * dm;
    s.mass_c = mass_inf + prop.phi[2] * da + prop.phi[3] * dm;
    s.mean_air_c = air_inf + (prop.psi[0] * da + prop.psi[1] * dm) / dt_s;
    return s;
}

}  // namespace packetgrid::pem
