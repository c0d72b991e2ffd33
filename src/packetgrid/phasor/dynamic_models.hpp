// SPDX-License-Identifier: MIT
#pragma once

// The dynamic models of a transient-stability run, with their parameters in PSS/E's DYR
// order and units (per unit on the machine's base mBase, seconds). docs/dynamics.md gives
// each model's equations and where they come from.

#include <string>
#include <variant>
#include <vector>

#include "packetgrid/grid/case.hpp"
#include "packetgrid/phasor/dyr_reader.hpp"

namespace packetgrid::phasor {

/// Classical machine: constant voltage behind the source reactance ZX of the RAW record.
/// H = 0 makes it an infinite bus (fixed angle and speed), as in PSS/E.
struct Gencls {
    double h_s = 0.0, d_pu = 0.0;
};

/// Round-rotor machine with PSS/E's quadratic saturation through S(1.0), S(1.2); x''q = x''d.
struct Genrou {
    double td0p_s = 0, td0pp_s = 0, tq0p_s = 0, tq0pp_s = 0;
    double h_s = 0, d_pu = 0;
    double xd = 0, xq = 0, xdp = 0, xqp = 0, xdpp = 0, xl = 0;
    double s10 = 0, s12 = 0;
};

/// IEEE type DC2 (EXDC2; IEEEX1 has the same structure and is read into it).
struct Exdc2 {
    double tr_s = 0, ka = 0, ta_s = 0, tb_s = 0, tc_s = 0, vrmax = 0, vrmin = 0, ke = 0, te_s = 0,
           kf = 0, tf1_s = 0, sw = 0, e1 = 0, se1 = 0, e2 = 0, se2 = 0;
};

/// IEEE type AC1A with its rectifier regulation FEX(IN).
struct Esac1a {
    double tr_s = 0, tb_s = 0, tc_s = 0, ka = 0, ta_s = 0, vamax = 0, vamin = 0, te_s = 0, kf = 0,
           tf_s = 0, kc = 0, kd = 0, ke = 0, e1 = 0, se1 = 0, e2 = 0, se2 = 0, vrmax = 0, vrmin = 0;
};

/// Simplified excitation system.
struct Sexs {
    double ta_tb = 0, tb_s = 0, k = 0, te_s = 0, emin = 0, emax = 0;
};

/// IEEE type ST1 (potential-source static exciter).
struct Exst1 {
    double tr_s = 0, vimax = 0, vimin = 0, tc_s = 0, tb_s = 0, ka = 0, ta_s = 0, vrmax = 0,
           vrmin = 0, kc = 0, kf = 0, tf_s = 0;
};

/// Steam turbine-governor TGOV1.
struct Tgov1 {
    double r_pu = 0, t1_s = 0, vmax = 0, vmin = 0, t2_s = 0, t3_s = 0, dt = 0;
};

/// IEEE type 1 speed governor (IEEEG1), the high-pressure outputs K1, K3, K5, K7 on this
/// machine; a second (low-pressure) machine is not modelled (K2, K4, K6, K8 must be 0).
struct Ieeeg1 {
    double k = 0, t1_s = 0, t2_s = 0, t3_s = 0, uo = 0, uc = 0, pmax = 0, pmin = 0, t4_s = 0,
           k1 = 0, k2 = 0, t5_s = 0, k3 = 0, k4 = 0, t6_s = 0, k5 = 0, k6 = 0, t7_s = 0, k7 = 0,
           k8 = 0;
};

/// A generator without dynamics (a renewable plant in the engine): it holds its power-flow
/// active power and, by reactive power within [Qmin, Qmax], its bus voltage, as a PV bus of
/// the power flow does; at a reactive limit it holds the limit instead.
struct StaticSource {};

using MachineModel = std::variant<Gencls, Genrou, StaticSource>;
using ExciterModel = std::variant<std::monostate, Exdc2, Esac1a, Sexs, Exst1>;
using GovernorModel = std::variant<std::monostate, Tgov1, Ieeeg1>;

/// A generator of the case with its machine, exciter and governor.
struct PlantModel {
    int generator = 0;  ///< row in Case::generators
    MachineModel machine;
    ExciterModel exciter;
    GovernorModel governor;
    std::string name;      ///< "<bus>_<id>"
    int line = 0;          ///< DYR line of the machine record
    int exciter_line = 0;  ///< and of its exciter's and governor's (0 when absent)
    int governor_line = 0;
};

/// A branch status change read from a DYR Toggle.
struct ToggleEvent {
    double t_s = 0.0;
    int branch = 0;  ///< row in Case::branches
    int line = 0;
};

struct DynamicModels {
    std::vector<PlantModel> plants;
    /// Generators without dynamics (rows in Case::generators): StaticSource plants, appended
    /// after the plants of the machine records (the engine's renewables).
    std::vector<int> static_generators;
    std::vector<ToggleEvent> toggles;
    std::vector<std::string> warnings;
};

struct DynamicModelOptions {
    /// A DYR model we do not implement (a stabilizer, another exciter) is an error naming it
    /// and its line; with this set it is skipped with a warning instead (the machine then runs
    /// without it).
    bool skip_unsupported = false;
    /// Generators that need no machine record: they become DynamicModels::static_generators.
    std::vector<int> static_generators;
};

/// Binds a DYR file to a case: each machine record to the in-service generator with its bus
/// and id, exciters and governors to their machine. Throws core::ConfigError naming the DYR
/// file, line, record and parameter for: a model that is not supported, a record with the
/// wrong number of parameters, a parameter outside its range, a record naming no generator of
/// the case, a second machine model for one generator, an exciter or governor without a
/// machine. In-service generators without a machine record are refused too: a transient
/// simulation needs every source's dynamics.
DynamicModels bind_dynamic_models(const grid::Case& c,
                                  const DyrFile& dyr,
                                  const DynamicModelOptions& options = {});

/// The DYR model names that bind_dynamic_models reads.
std::vector<std::string> supported_dyr_models();

}  // namespace packetgrid::phasor
