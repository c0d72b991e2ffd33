// SPDX-License-Identifier: MIT
#pragma once

#include <Eigen/Sparse>
#include <complex>
#include <vector>

#include "packetgrid/grid/case.hpp"

namespace packetgrid::phasor::detail {

using Complex = std::complex<double>;

/// The network's admittance matrix with a pattern that never changes: every branch of the
/// case has its entries (explicit zeros while it is out of service) and every bus its
/// diagonal, so the Jacobian's pattern, and KLU's symbolic analysis, survive every event.
class Network {
  public:
    explicit Network(const grid::Case& c);

    /// Rebuilds the values: the branches in service, the bus shunts, and `extra` (per bus,
    /// system pu: load admittances and fault shunts).
    void rebuild(const std::vector<Complex>& extra);

    const Eigen::SparseMatrix<Complex>& ybus() const { return y_; }
    std::vector<bool>& branch_in_service() { return in_service_; }
    const std::vector<bool>& branch_in_service() const { return in_service_; }
    /// From-end complex power of a branch with voltages `vf`, `vt` at its ends, system pu.
    Complex branch_flow(int branch, Complex vf, Complex vt) const;

  private:
    const grid::Case& c_;
    std::vector<bool> in_service_;
    Eigen::SparseMatrix<Complex> y_;
};

}  // namespace packetgrid::phasor::detail
