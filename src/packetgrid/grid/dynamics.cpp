// SPDX-License-Identifier: MIT
#include "packetgrid/grid/dynamics.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"
#include "packetgrid/core/sim_time.hpp"

namespace packetgrid::grid {

namespace {

// The options, refused first (before the bookkeeping looks at the machines).
const GridOptions& checked(const GridOptions& options) {
    core::require_valid(options, "grid");
    return options;
}

}  // namespace

GridDynamics::GridDynamics(Case c, std::vector<MachineSpec> machines, const GridOptions& options)
    : case_(std::move(c)),
      specs_(std::move(machines)),
      options_(checked(options)),
      book_(case_, specs_) {
    nm_ = static_cast<int>(specs_.size());
    const double base = case_.base_mva;
    for (const MachineSpec& s : specs_) {
        const Generator& g = case_.generators[static_cast<std::size_t>(s.generator)];
        const double ratio = g.mbase_mva / base;
        machine_bus_.push_back(case_.bus_index(g.bus));
        in_service_.push_back(g.in_service);
        y_.push_back(ratio / s.params.xd_pu);
        m_.push_back(2.0 * s.params.h_s * ratio);
        d_.push_back(s.params.d_pu * ratio);
        s_ratio_.push_back(ratio);
        vmin_.push_back(g.pmin_mw / g.mbase_mva);
        vmax_.push_back(g.pmax_mw / g.mbase_mva);
    }
    p_ref_mw_.assign(static_cast<std::size_t>(nm_), 0.0);
    p_initial_mw_.assign(static_cast<std::size_t>(nm_), 0.0);
    x_ = Eigen::VectorXd::Zero(4 * nm_);
    k1_ = k2_ = k3_ = k4_ = tmp_ = x_;
}

const Generator& GridDynamics::machine_generator(int machine) const {
    return book_.machine_generator(case_, machine);
}

const std::string& GridDynamics::machine_name(int machine) const {
    return machine_generator(machine).name;
}

int GridDynamics::add_injection(const std::vector<int>& bus_numbers) {
    return book_.add_injection(case_, bus_numbers);
}

void GridDynamics::set_injection_mw(int handle, double p_mw) {
    if (book_.set_injection_mw(handle, p_mw)) inputs_dirty_ = true;
}

void GridDynamics::set_p_ref_mw(int machine, double p_mw) {
    p_ref_mw_[static_cast<std::size_t>(machine)] = p_mw;
}

void GridDynamics::initialize() {
    const double base = case_.base_mva;
    // The DC power flow of the dispatch with the injections' initial values as load.
    Case pf = case_;
    book_.take_injections_from_loads(pf);
    const DcPowerFlowResult flow = solve_dc_power_flow(pf);
    for (std::size_t g = 0; g < case_.generators.size(); ++g)
        case_.generators[g].pg_mw = flow.pg_mw[g];

    const auto nb = static_cast<Eigen::Index>(case_.buses.size());
    p_load_ = Eigen::VectorXd::Zero(nb);
    p_fixed_ = Eigen::VectorXd::Zero(nb);
    renewables_mw_ = 0.0;
    for (Eigen::Index b = 0; b < nb; ++b) {
        const Bus& bus = case_.buses[static_cast<std::size_t>(b)];
        p_load_[b] = bus.pd_mw / base;
        p_fixed_[b] = -(bus.pd_mw + bus.gs_mw) / base;
    }
    for (const Generator& g : case_.generators)
        if (g.in_service && g.is_renewable()) {
            p_fixed_[case_.bus_index(g.bus)] += g.pg_mw / base;
            renewables_mw_ += g.pg_mw;
        }
    build_network();
    p_fixed_ -= dc_.pbusinj;

    for (int i = 0; i < nm_; ++i) {
        const auto& s = specs_[static_cast<std::size_t>(i)];
        const Generator& g = case_.generators[static_cast<std::size_t>(s.generator)];
        const double pg = g.in_service ? g.pg_mw : 0.0;
        const double theta =
            flow.va_deg[static_cast<std::size_t>(machine_bus_[static_cast<std::size_t>(i)])] *
            std::numbers::pi / 180.0;
        const double x1 = pg / g.mbase_mva;
        x_[4 * i + 0] = theta + pg / base / y_[static_cast<std::size_t>(i)];
        x_[4 * i + 1] = 1.0;
        x_[4 * i + 2] = x1;
        x_[4 * i + 3] = (1.0 - s.params.t2_s / s.params.t3_s) * x1;
        p_ref_mw_[static_cast<std::size_t>(i)] = pg;
        p_initial_mw_[static_cast<std::size_t>(i)] = pg;
    }
    inputs_dirty_ = true;
    refresh_inputs();
    for (std::size_t a = 0; a < book_.area_numbers().size(); ++a)
        book_.set_tie_schedule_mw(static_cast<int>(a), p_tie_mw(static_cast<int>(a)));
    t_s_ = 0.0;
    steps_ = 0;
}

void GridDynamics::build_network() {
    dc_ = make_dc_model(case_);
    k_ = dc_.bbus;
    for (int i = 0; i < nm_; ++i)
        if (in_service_[static_cast<std::size_t>(i)])
            k_.coeffRef(machine_bus_[static_cast<std::size_t>(i)],
                        machine_bus_[static_cast<std::size_t>(i)]) +=
                y_[static_cast<std::size_t>(i)];
    k_.makeCompressed();
    k_lu_ = std::make_unique<Eigen::SparseLU<Eigen::SparseMatrix<double>>>(k_);
    if (k_lu_->info() != Eigen::Success)
        throw core::SolverError(case_.source.string() +
                                ": the network with machine internal nodes is singular (an "
                                "island without a machine?)");
    const auto nb = k_.rows();
    const auto n_obs =
        static_cast<Eigen::Index>(nm_ + static_cast<int>(book_.area_numbers().size()));
    Eigen::MatrixXd w = Eigen::MatrixXd::Zero(nb, n_obs);  // W^T
    z_const_ = Eigen::VectorXd::Zero(n_obs);
    for (int i = 0; i < nm_; ++i)
        if (in_service_[static_cast<std::size_t>(i)])
            w(machine_bus_[static_cast<std::size_t>(i)], i) = -y_[static_cast<std::size_t>(i)];
    for (std::size_t a = 0; a < book_.area_numbers().size(); ++a) {
        const auto col = static_cast<Eigen::Index>(nm_) + static_cast<Eigen::Index>(a);
        for (const auto [l, sign] : book_.ties(static_cast<int>(a))) {
            const Branch& br = case_.branches[static_cast<std::size_t>(l)];
            const double b = dc_.b_pu[static_cast<std::size_t>(l)];
            w(case_.bus_index(br.f_bus), col) += sign * b;
            w(case_.bus_index(br.t_bus), col) -= sign * b;
            z_const_[col] += sign * dc_.pfinj[l];
        }
    }
    z_ = k_lu_->solve(w).transpose();  // K is symmetric
    g_ = Eigen::MatrixXd::Zero(n_obs, nm_);
    for (int j = 0; j < nm_; ++j) {
        if (!in_service_[static_cast<std::size_t>(j)]) continue;
        g_.col(j) =
            z_.col(machine_bus_[static_cast<std::size_t>(j)]) * y_[static_cast<std::size_t>(j)];
        g_(j, j) += y_[static_cast<std::size_t>(j)];
    }
    inputs_dirty_ = true;
}

Eigen::VectorXd GridDynamics::bus_injections_pu() const {
    Eigen::VectorXd p = p_fixed_;
    book_.add_injections_pu(p, case_.base_mva);
    return p;
}

void GridDynamics::refresh_inputs() {
    if (!inputs_dirty_) return;
    z_inputs_ = z_ * bus_injections_pu() + z_const_;
    z_load_ = z_ * p_load_;
    inputs_dirty_ = false;
}

double GridDynamics::coi_dw(const Eigen::VectorXd& x) const {
    double num = 0.0, den = 0.0;
    for (int i = 0; i < nm_; ++i) {
        if (!in_service_[static_cast<std::size_t>(i)]) continue;
        num += m_[static_cast<std::size_t>(i)] * (x[4 * i + 1] - 1.0);
        den += m_[static_cast<std::size_t>(i)];
    }
    return den > 0.0 ? num / den : 0.0;
}

void GridDynamics::derivative(const Eigen::VectorXd& x, Eigen::VectorXd& dx) const {
    const double omega0 = 2.0 * std::numbers::pi * options_.frequency_hz;
    const double dw_coi = coi_dw(x);
    const double load_term = -options_.load_damping * dw_coi;
    for (int i = 0; i < nm_; ++i) {
        const auto u = static_cast<std::size_t>(i);
        if (!in_service_[u]) {
            dx.segment<4>(4 * i).setZero();
            continue;
        }
        double pe = z_inputs_[i] + load_term * z_load_[i];
        for (int j = 0; j < nm_; ++j) pe += g_(i, j) * x[4 * j];
        const auto& p = specs_[u].params;
        const double w = x[4 * i + 1] - 1.0;
        const double x1 = x[4 * i + 2], x2 = x[4 * i + 3];
        const double lead = p.t2_s / p.t3_s;
        const double pm = (lead * x1 + x2 - p.dt_pu * w) * s_ratio_[u];
        double dx1 = (p_ref_mw_[u] / (s_ratio_[u] * case_.base_mva) - w / p.r_pu - x1) / p.t1_s;
        // Non-windup valve limits (TGOV1 VMIN/VMAX).
        if ((x1 >= vmax_[u] && dx1 > 0.0) || (x1 <= vmin_[u] && dx1 < 0.0)) dx1 = 0.0;
        dx[4 * i + 0] = omega0 * w;
        dx[4 * i + 1] = (pm - pe - d_[u] * w) / m_[u];
        dx[4 * i + 2] = dx1;
        dx[4 * i + 3] = ((1.0 - lead) * x1 - x2) / p.t3_s;
    }
}

void GridDynamics::step() {
    refresh_inputs();
    const double h = options_.step_s;
    derivative(x_, k1_);
    tmp_ = x_ + 0.5 * h * k1_;
    derivative(tmp_, k2_);
    tmp_ = x_ + 0.5 * h * k2_;
    derivative(tmp_, k3_);
    tmp_ = x_ + h * k3_;
    derivative(tmp_, k4_);
    x_ += (h / 6.0) * (k1_ + 2.0 * k2_ + 2.0 * k3_ + k4_);
    for (int i = 0; i < nm_; ++i)
        x_[4 * i + 2] = std::clamp(x_[4 * i + 2], vmin_[static_cast<std::size_t>(i)],
                                   vmax_[static_cast<std::size_t>(i)]);
    ++steps_;
    // Time from the step count, so that it never drifts from the integer-microsecond clock.
    t_s_ = (steps_ * core::SimTime::from_seconds(h)).seconds();
}

void GridDynamics::step_load(const std::vector<int>& bus_rows, double delta_mw) {
    const std::vector<double> parts = share_load_step(case_, bus_rows, delta_mw);
    const double base = case_.base_mva;
    for (std::size_t k = 0; k < bus_rows.size(); ++k) {
        const int b = bus_rows[k];
        p_load_[b] += parts[k] / base;
        p_fixed_[b] -= parts[k] / base;
    }
    inputs_dirty_ = true;
}

void GridDynamics::trip_machine(int machine) {
    in_service_[static_cast<std::size_t>(machine)] = false;
    build_network();
}

void GridDynamics::trip_branch(int branch_row) {
    case_.branches[static_cast<std::size_t>(branch_row)].in_service = false;
    build_network();
}

double GridDynamics::f_coi_hz() const {
    return options_.frequency_hz * (1.0 + coi_dw(x_));
}

double GridDynamics::area_f_hz(int area) const {
    double num = 0.0, den = 0.0;
    for (int i = 0; i < nm_; ++i) {
        if (!in_service_[static_cast<std::size_t>(i)] || book_.machine_area(i) != area) continue;
        num += m_[static_cast<std::size_t>(i)] * (x_[4 * i + 1] - 1.0);
        den += m_[static_cast<std::size_t>(i)];
    }
    const double dw = den > 0.0 ? num / den : coi_dw(x_);
    return options_.frequency_hz * (1.0 + dw);
}

double GridDynamics::observable_pu(Eigen::Index row) const {
    double p = z_inputs_[row] - options_.load_damping * coi_dw(x_) * z_load_[row];
    for (int j = 0; j < nm_; ++j) p += g_(row, j) * x_[4 * j];
    return p;
}

double GridDynamics::p_tie_mw(int area) const {
    return observable_pu(static_cast<Eigen::Index>(nm_ + area)) * case_.base_mva;
}

double GridDynamics::machine_pe_mw(int machine) const {
    if (!in_service_[static_cast<std::size_t>(machine)]) return 0.0;
    return observable_pu(machine) * case_.base_mva;
}

double GridDynamics::machine_pm_mw(int machine) const {
    const auto u = static_cast<std::size_t>(machine);
    if (!in_service_[u]) return 0.0;
    const auto& p = specs_[u].params;
    const double lead = p.t2_s / p.t3_s;
    return (lead * x_[4 * machine + 2] + x_[4 * machine + 3] -
            p.dt_pu * (x_[4 * machine + 1] - 1.0)) *
           s_ratio_[u] * case_.base_mva;
}

double GridDynamics::load_mw() const {
    return p_load_.sum() * case_.base_mva * (1.0 + options_.load_damping * coi_dw(x_));
}

double GridDynamics::natural_bias_mw_per_hz(int area) const {
    double beta = 0.0;
    for (int i = 0; i < nm_; ++i) {
        const auto u = static_cast<std::size_t>(i);
        if (!in_service_[u] || book_.machine_area(i) != area) continue;
        beta +=
            (1.0 / specs_[u].params.r_pu + specs_[u].params.d_pu) * s_ratio_[u] * case_.base_mva;
    }
    return (beta + options_.load_damping * book_.area_load_mw(case_, area)) / options_.frequency_hz;
}

std::vector<double> GridDynamics::branch_flows_mw() const {
    Eigen::VectorXd p = bus_injections_pu() - options_.load_damping * coi_dw(x_) * p_load_;
    for (int i = 0; i < nm_; ++i)
        if (in_service_[static_cast<std::size_t>(i)])
            p[machine_bus_[static_cast<std::size_t>(i)]] +=
                y_[static_cast<std::size_t>(i)] * x_[4 * i];
    const Eigen::VectorXd theta = k_lu_->solve(p);
    const Eigen::VectorXd f = dc_.bf * theta + dc_.pfinj;
    std::vector<double> out(static_cast<std::size_t>(f.size()));
    for (Eigen::Index l = 0; l < f.size(); ++l)
        out[static_cast<std::size_t>(l)] = f[l] * case_.base_mva;
    return out;
}

}  // namespace packetgrid::grid
