// SPDX-License-Identifier: MIT
#pragma once

// The state of a transient simulation and the steps of its solver (the pimpl of
// TransientSimulation): the unknowns, the network, the loads and injections, the Jacobian
// with its fixed pattern and KLU factorization, the anti-windup flags, the event queue.

#include <Eigen/KLUSupport>
#include <Eigen/Sparse>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "packetgrid/phasor/detail/network.hpp"
#include "packetgrid/phasor/detail/plant_equations.hpp"
#include "packetgrid/phasor/transient_simulation.hpp"

namespace packetgrid::phasor {

namespace detail {

// The constant-current and constant-power parts of a bus's load (system pu at V0), the
// constant-impedance part being in the admittance matrix.
struct ZipLoad {
    int bus = 0;
    double v0 = 1.0;
    double p_i = 0, q_i = 0, p_p = 0, q_p = 0;
};

// The current a ZIP load injects (minus what it draws) at V = vr + j vi.
template <class S>
void zip_current(const ZipLoad& l, double floor_pu, const S& vr, const S& vi, S& ir, S& ii) {
    using std::sqrt;
    const S vm = sqrt(vr * vr + vi * vi);
    const S g = detail::value_of(vm) >= floor_pu ? constant_like(vm, 1.0)
                                                 : S((vm * vm) / (floor_pu * floor_pu));
    const S p = l.p_i * vm / l.v0 + l.p_p * g;
    const S q = l.q_i * vm / l.v0 + l.q_p * g;
    // I = conj(S / V) drawn, so injected -conj(S) / conj(V) = -(p - jq)(vr + jvi) / |V|^2
    const S v2 = vr * vr + vi * vi;
    ir = -(p * vr + q * vi) / v2;
    ii = -(p * vi - q * vr) / v2;
}

}  // namespace detail

struct TransientSimulation::Impl {
    grid::Case c;
    TransientOptions opt;
    std::vector<detail::CompiledPlant> plants;
    std::vector<int> first_state;                                   // per plant, in z
    std::vector<std::array<int, detail::kMaxWindupLimits>> pinned;  // -1 lo, 0 free, +1 hi
    std::vector<detail::PlantMonitor> monitors;
    int nx = 0, nb = 0, n = 0;
    Eigen::VectorXd z, z_prev, f_prev, residual;
    std::vector<bool> bus_isolated;
    std::unique_ptr<detail::Network> net;
    std::vector<detail::Complex> load_y, fault_y;
    std::vector<detail::ZipLoad> zip;
    // Constant-power injections, one per bus (a ZIP entry with only its constant-power part,
    // negative: it supplies), and what they are set to before the load-frequency term.
    std::vector<detail::ZipLoad> injections;
    std::vector<double> injection_pu, load_p0_pu;
    std::vector<double> v0;

    Eigen::SparseMatrix<double> jac;
    Eigen::KLU<Eigen::SparseMatrix<double>> klu;
    bool jac_valid = false;
    double jac_h = -1.0;
    std::vector<std::vector<int>> plant_slots;  // (ns + 2)^2 positions in jac's values
    std::vector<int> y_slots;                   // 4 per Y nonzero, in Y's storage order
    std::vector<int> bus_diag_slots;            // 4 per bus

    double t = 0.0;
    SolverStats stats;
    std::vector<Event> pending, applied;

    Impl(const grid::Case& cs,
         const DynamicModels& models,
         const TransientOptions& o,
         const std::vector<double>& injection_mw);
    void initialize(const DynamicModels& models);
    void check_steady_state();
    double coi_dw() const;
    void refresh_injections();
    template <class F>
    void for_each_zip(F&& f) const {
        for (const detail::ZipLoad& l : zip) f(l);
        for (const detail::ZipLoad& l : injections)
            if (l.p_p != 0.0 || l.q_p != 0.0) f(l);
    }
    void build_pattern();
    int slot(int row, int col) const;
    void eval_residual(double h);
    void refresh_jacobian(double h);
    void newton(double h, const char* what);
    bool update_limits();
    void step(double h);
    void accept();
    void apply(const Event& e);
    void resolve_network();
    void rebuild_network();
    std::string where(int row) const;
    double v_r(int k) const { return z[nx + 2 * k]; }
    double v_i(int k) const { return z[nx + 2 * k + 1]; }
};

}  // namespace packetgrid::phasor
