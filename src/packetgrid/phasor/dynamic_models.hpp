// SPDX-License-Identifier: MIT
#pragma once

// The dynamic models of a transient-stability run and their binding to a case. Each model is
// one header of models/ (its DYR parameters as a field list in PSS/E's order and units, per
// unit on the machine's base mBase and seconds; its derived constants, initialization,
// equations and state names); the three variants below list them. Everything that
// dispatches on a model does so by std::visit over these, so no dispatch can leave a model
// out, and a model that lacks a part fails to compile. docs/dynamics.md gives each model's
// equations and where they come from, and "Adding a model" the recipe.

#include <string>
#include <variant>
#include <vector>

#include "packetgrid/grid/case.hpp"
#include "packetgrid/phasor/dyr_reader.hpp"
#include "packetgrid/phasor/models/esac1a.hpp"
#include "packetgrid/phasor/models/exdc2.hpp"
#include "packetgrid/phasor/models/exst1.hpp"
#include "packetgrid/phasor/models/gencls.hpp"
#include "packetgrid/phasor/models/genrou.hpp"
#include "packetgrid/phasor/models/ieeeg1.hpp"
#include "packetgrid/phasor/models/no_exciter.hpp"
#include "packetgrid/phasor/models/no_governor.hpp"
#include "packetgrid/phasor/models/sexs.hpp"
#include "packetgrid/phasor/models/static_source.hpp"
#include "packetgrid/phasor/models/tgov1.hpp"

namespace packetgrid::phasor {

// The models, in the order supported_dyr_models() and docs/dynamics.md list them; the first
// of each list is what a default-constructed PlantModel has.
using MachineModel = std::variant<Gencls, Genrou, StaticSource>;
using ExciterModel = std::variant<NoExciter, Exdc2, Esac1a, Sexs, Exst1>;
using GovernorModel = std::variant<NoGovernor, Tgov1, Ieeeg1>;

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

/// The DYR model names that bind_dynamic_models reads, in the variants' order.
std::vector<std::string> supported_dyr_models();

/// The parameter tables of docs/dynamics.md (Markdown), generated from the models' field
/// lists: per DYR model its parameters in DYR order with unit, rule and meaning.
std::string dyr_parameter_tables();

}  // namespace packetgrid::phasor
