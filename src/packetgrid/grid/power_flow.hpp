// SPDX-License-Identifier: MIT
#pragma once

// Power flow in MATPOWER's conventions (makeBdc.m, makeYbus.m, runpf.m), so that results
// equal MATPOWER's: the DC model ignores resistance and charging, scales the series
// susceptance by the tap, enters phase shifts as injections and bus shunt conductance as
// load; angles are referred to the REF bus's stored angle; the REF generator takes the
// residual.

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <complex>
#include <vector>

#include "packetgrid/grid/case.hpp"

namespace packetgrid::grid {

/// The DC network of a case, in per unit on the system base, rows in case order.
/// Out-of-service branches keep their (zero) rows so that indices match the case.
struct DcModel {
    Eigen::SparseMatrix<double> bbus;  ///< nbus x nbus
    Eigen::SparseMatrix<double> bf;    ///< nbranch x nbus: flow = bf * theta + pfinj
    Eigen::VectorXd pbusinj;           ///< phase-shift injections (per unit)
    Eigen::VectorXd pfinj;
    std::vector<double> b_pu;  ///< series susceptance used, 1 / (x tap); 0 when out of service
};

/// Builds the DC model; an in-service branch with x = 0 throws core::ConfigError naming the
/// file, line and row.
DcModel make_dc_model(const Case& c);

/// Connected groups of buses (isolated buses excluded) with the REF bus each uses. Throws
/// core::ConfigError for an island without a REF bus, naming some of its buses.
struct Islands {
    std::vector<int> island_of_bus;  ///< -1 for isolated buses
    std::vector<int> ref_bus;        ///< bus row of each island's reference
};
Islands find_islands(const Case& c);

struct DcPowerFlowResult {
    std::vector<double> va_deg;  ///< per bus, case order
    std::vector<double> pf_mw;   ///< per branch, from-end flow
    std::vector<double> pg_mw;   ///< per generator (REF generator updated)
};
DcPowerFlowResult solve_dc_power_flow(const Case& c);

/// MATPOWER's makePTDF with each island's REF bus as slack: nbranch x nbus, MW of branch
/// flow per MW injected at a bus and withdrawn at the slack (slack columns are zero).
Eigen::MatrixXd make_ptdf(const Case& c);

/// A branch's two-port in MATPOWER's model (makeYbus.m): series admittance, charging split
/// between the ends, an off-nominal tap and phase shift at the from end; I_f = yff V_f + yft
/// V_t, I_t = ytf V_f + ytt V_t, per unit on the system base.
struct BranchAdmittance {
    std::complex<double> yff, yft, ytf, ytt;
};
BranchAdmittance branch_admittance(const Branch& br);

struct AcPowerFlowOptions {
    /// Newton-Raphson stops when the largest mismatch (per unit) is below this. MATPOWER's
    /// default is 1e-8; we go further so the answer is MATPOWER's to its own accuracy.
    double tolerance_pu = 1e-10;
    int max_iterations = 20;
    /// MATPOWER's ENFORCE_Q_LIMS: a PV bus whose machines would exceed their reactive range
    /// becomes PQ with them at the limit, and the flow is solved again (all violators at
    /// once, until none is left). The REF bus is never limited.
    bool enforce_q_limits = false;
};

struct AcPowerFlowResult {
    bool converged = false;
    int iterations = 0;
    double max_mismatch_pu = 0.0;
    std::vector<double> vm_pu, va_deg;  ///< per bus
    std::vector<double> pf_mw;          ///< per branch, from-end active flow
    std::vector<double> pg_mw;          ///< per generator (REF generator updated)
    /// Per generator: its reactive output (a bus's shared in proportion to the machines'
    /// reactive ranges, equally when a range is not finite), and whether it sits at a limit.
    std::vector<double> qg_mvar;
    std::vector<bool> at_q_limit;
};
/// Newton-Raphson in polar form; reactive limits only with enforce_q_limits. Convergence is a
/// status (a case that does not converge is a result, not an exception).
AcPowerFlowResult solve_ac_power_flow(const Case& c, const AcPowerFlowOptions& options = {});

}  // namespace packetgrid::grid
