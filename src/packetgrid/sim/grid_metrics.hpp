// SPDX-License-Identifier: MIT
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "packetgrid/grid/dynamics.hpp"

namespace packetgrid::sim {

/// Frequency, ACE and generator figures of a grid run, accumulated every grid step.
///
/// deviation_cost is the paper's Eq. (1) objective over the run: the integral of
/// c_G (P_G - P_G^r)^2 dt with c_G the case's quadratic cost coefficient ($/MW^2 h; 1 when
/// the case has none) and P_G^r the initial schedule, in $.
class GridMetrics {
  public:
    GridMetrics() = default;
    explicit GridMetrics(const grid::GridModel& g);

    void add(const grid::GridModel& g, double dt_s, const std::function<double(int)>& ace_mw);
    double last_ace_mw(int area) const { return last_ace_[static_cast<std::size_t>(area)]; }
    /// Writes frequency, ace and generators into `summary`; `area_name` maps area numbers.
    void to_json(const grid::GridModel& g,
                 const std::function<std::string(int)>& area_name,
                 nlohmann::ordered_json& summary) const;

  private:
    double f0_hz_ = 60.0;
    double nadir_hz_ = 1e300, zenith_hz_ = -1e300, max_abs_dev_hz_ = 0.0, sq_dev_ = 0.0;
    double time_s_ = 0.0;
    double vm_min_pu_ = 1e300, vm_max_pu_ = -1e300;  ///< AC grids only
    std::vector<double> last_ace_, ace_sq_, ace_max_;
    std::vector<double> cost_coefficient_, gen_max_dev_, gen_cost_;
};

}  // namespace packetgrid::sim
