// SPDX-License-Identifier: MIT
#include "packetgrid/phasor/ac_grid_dynamics.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <limits>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"
#include "packetgrid/core/sim_time.hpp"
#include "packetgrid/phasor/transient_simulation.hpp"

namespace packetgrid::phasor {

PlantModel typical_plant(const grid::MachineParams& mp, const grid::Generator& gen, int row) {
    PlantModel p;
    p.generator = row;
    p.name = gen.name;
    Genrou g;
    g.td0p_s = 8.0;
    g.td0pp_s = 0.03;
    g.tq0p_s = 0.4;
    g.tq0pp_s = 0.05;
    g.h_s = mp.h_s;
    g.d_pu = mp.d_pu;
    g.xd = 1.8;
    g.xq = 1.7;
    g.xdp = mp.xd_pu;
    g.xqp = std::max(0.55, 1.1 * mp.xd_pu);
    g.xdpp = mp.xd_pu * 5.0 / 6.0;
    g.xl = std::min(0.2, 0.5 * g.xdpp);
    if (!(g.xdp < g.xq))
        throw core::ConfigError(fmt::format(
            "grid: machine '{}': xd_pu = {} is too large for the AC model's GENROU (x'd < Xq = "
            "1.7)",
            gen.name, mp.xd_pu));
    p.machine = g;
    Sexs e;
    e.ta_tb = 0.1;
    e.tb_s = 10.0;
    e.k = 100.0;
    e.te_s = 0.05;
    e.emin = 0.0;
    e.emax = 5.0;
    p.exciter = e;
    Tgov1 t;
    t.r_pu = mp.r_pu;
    t.t1_s = mp.t1_s;
    t.t2_s = mp.t2_s;
    t.t3_s = mp.t3_s;
    t.dt = mp.dt_pu;
    t.vmax = gen.pmax_mw / gen.mbase_mva;
    t.vmin = gen.pmin_mw / gen.mbase_mva;
    p.governor = t;
    return p;
}

namespace {

// The options, refused first (before the bookkeeping looks at the machines).
const grid::GridOptions& checked(const grid::GridOptions& options) {
    core::require_valid(options, "grid");
    return options;
}

}  // namespace

AcGridDynamics::AcGridDynamics(grid::Case c,
                               std::vector<grid::MachineSpec> machines,
                               const grid::GridOptions& options,
                               const std::optional<DyrFile>& dyr,
                               const LoadModel& loads)
    : case_(std::move(c)),
      specs_(std::move(machines)),
      options_(checked(options)),
      book_(case_, specs_),
      loads_(loads) {
    // Renewables hold their power-flow P and Q in time (their voltage support is in the
    // power flow, as PV buses).
    DynamicModelOptions dmo;
    for (std::size_t i = 0; i < case_.generators.size(); ++i)
        if (case_.generators[i].in_service && case_.generators[i].is_renewable())
            dmo.static_generators.push_back(static_cast<int>(i));
    if (dyr) {
        models_ = bind_dynamic_models(case_, *dyr, dmo);
    } else {
        models_.static_generators = dmo.static_generators;
        for (const grid::MachineSpec& s : specs_)
            models_.plants.push_back(typical_plant(
                s.params, case_.generators[static_cast<std::size_t>(s.generator)], s.generator));
    }
    for (const grid::MachineSpec& s : specs_) {
        int found = -1;
        for (std::size_t k = 0; k < models_.plants.size(); ++k)
            if (models_.plants[k].generator == s.generator) found = static_cast<int>(k);
        plant_of_machine_.push_back(found);
    }
    p_ref_mw_.assign(specs_.size(), 0.0);
    p_initial_mw_.assign(specs_.size(), 0.0);
    tripped_.assign(specs_.size(), false);
}

AcGridDynamics::~AcGridDynamics() = default;

int AcGridDynamics::add_injection(const std::vector<int>& bus_numbers) {
    return book_.add_injection(case_, bus_numbers);
}

void AcGridDynamics::set_injection_mw(int handle, double p_mw) {
    book_.set_injection_mw(handle, p_mw);
}

void AcGridDynamics::initialize() {
    renewable_mw_.assign(case_.buses.size(), 0.0);
    renewables_mw_ = 0.0;
    for (const grid::Generator& g : case_.generators)
        if (g.is_renewable() && g.in_service) {
            renewable_mw_[static_cast<std::size_t>(case_.bus_index(g.bus))] += g.pg_mw;
            renewables_mw_ += g.pg_mw;
        }
    TransientOptions o;
    o.step_s = options_.step_s;
    o.frequency_hz = options_.frequency_hz;
    o.load_damping = options_.load_damping;
    o.loads = loads_;
    o.enforce_q_limits = true;
    sim_ = std::make_unique<TransientSimulation>(case_, models_, o, book_.injection_per_bus_mw());
    for (std::size_t m = 0; m < specs_.size(); ++m) {
        p_initial_mw_[m] = sim_->pe_mw(plant_of_machine_[m]);
        p_ref_mw_[m] = p_initial_mw_[m];
        sim_->set_power_reference_mw(plant_of_machine_[m], p_ref_mw_[m]);
    }
    for (std::size_t a = 0; a < book_.area_numbers().size(); ++a)
        book_.set_tie_schedule_mw(static_cast<int>(a), p_tie_mw(static_cast<int>(a)));
    loss_allowance_mw_ = area_losses_mw();
    t_s_ = 0.0;
    steps_ = 0;
}

void AcGridDynamics::apply_bus_injections() {
    const std::vector<double> injection = book_.injection_per_bus_mw();
    for (std::size_t k = 0; k < injection.size(); ++k)
        sim_->set_injection_mw(static_cast<int>(k), injection[k]);
}

void AcGridDynamics::step() {
    apply_bus_injections();
    ++steps_;
    // Time from the step count, on the integer-microsecond clock, as the DC model keeps it.
    t_s_ = (steps_ * core::SimTime::from_seconds(options_.step_s)).seconds();
    sim_->advance_to(t_s_);
}

void AcGridDynamics::set_p_ref_mw(int machine, double p_mw) {
    p_ref_mw_[static_cast<std::size_t>(machine)] = p_mw;
    sim_->set_power_reference_mw(plant_of_machine_[static_cast<std::size_t>(machine)], p_mw);
}

void AcGridDynamics::step_load(const std::vector<int>& bus_rows, double delta_mw) {
    const std::vector<double> parts = grid::share_load_step(case_, bus_rows, delta_mw);
    std::vector<Event> steps;
    for (std::size_t k = 0; k < bus_rows.size(); ++k) {
        Event e;
        e.kind = Event::Kind::kLoadStep;
        e.bus = bus_rows[k];
        e.delta_mw = parts[k];
        e.label =
            fmt::format("load step at bus {}", case_.buses[static_cast<std::size_t>(e.bus)].number);
        steps.push_back(e);
    }
    sim_->apply_now(steps);  // one re-solution of the network for the whole step
}

void AcGridDynamics::trip_machine(int machine) {
    Event e;
    e.kind = Event::Kind::kTripGenerator;
    e.generator = specs_[static_cast<std::size_t>(machine)].generator;
    e.label = fmt::format("trip {}", machine_name(machine));
    sim_->apply_now({e});
    tripped_[static_cast<std::size_t>(machine)] = true;
}

void AcGridDynamics::trip_branch(int branch_row) {
    case_.branches[static_cast<std::size_t>(branch_row)].in_service = false;
    Event e;
    e.kind = Event::Kind::kTripBranch;
    e.branch = branch_row;
    e.label = fmt::format("trip branch row {}", branch_row + 1);
    sim_->apply_now({e});
}

double AcGridDynamics::frequency_of(const std::vector<int>& machines) const {
    double num = 0.0, den = 0.0;
    for (int m : machines) {
        if (tripped_[static_cast<std::size_t>(m)]) continue;
        const int p = plant_of_machine_[static_cast<std::size_t>(m)];
        num += sim_->inertia_mws(p) * (sim_->omega_pu(p) - 1.0);
        den += sim_->inertia_mws(p);
    }
    return options_.frequency_hz * (1.0 + (den > 0.0 ? num / den : 0.0));
}

double AcGridDynamics::f_coi_hz() const {
    std::vector<int> all(specs_.size());
    for (std::size_t m = 0; m < all.size(); ++m) all[m] = static_cast<int>(m);
    return frequency_of(all);
}

double AcGridDynamics::area_f_hz(int area) const {
    std::vector<int> in_area;
    for (std::size_t m = 0; m < specs_.size(); ++m)
        if (book_.machine_area(static_cast<int>(m)) == area && !tripped_[m])
            in_area.push_back(static_cast<int>(m));
    return in_area.empty() ? f_coi_hz() : frequency_of(in_area);
}

double AcGridDynamics::p_tie_mw(int area) const {
    double p = 0.0;
    for (const auto [l, sign] : book_.ties(area)) {
        // The from-end flow, signed out of the area: as the DC model's (lossless) tie flow.
        p += sign * sim_->branch_flow_mw(l);
    }
    return p;
}

double AcGridDynamics::p_tie_scheduled_mw(int area) const {
    return book_.tie_schedule_mw(area);
}

double AcGridDynamics::machine_pe_mw(int machine) const {
    if (tripped_[static_cast<std::size_t>(machine)]) return 0.0;
    return sim_->pe_mw(plant_of_machine_[static_cast<std::size_t>(machine)]);
}

double AcGridDynamics::machine_pm_mw(int machine) const {
    if (tripped_[static_cast<std::size_t>(machine)]) return 0.0;
    return sim_->pm_mw(plant_of_machine_[static_cast<std::size_t>(machine)]);
}

double AcGridDynamics::machine_p_ref_mw(int machine) const {
    return p_ref_mw_[static_cast<std::size_t>(machine)];
}

double AcGridDynamics::machine_p_initial_mw(int machine) const {
    return p_initial_mw_[static_cast<std::size_t>(machine)];
}

bool AcGridDynamics::machine_in_service(int machine) const {
    return !tripped_[static_cast<std::size_t>(machine)];
}

double AcGridDynamics::load_mw() const {
    double p = 0.0;
    for (int k = 0; k < sim_->bus_count(); ++k) p += sim_->load_mw(k);
    return p;
}

// Loads and renewables as metered, with each area's loss allowance added to its loads in
// proportion to them: the area's network losses at the initial operating point (generation
// minus net interchange minus load), which an operator carries as a constant. The MPC's
// lossless balance then closes; a loss measured anew at every sample would carry the
// transient flows of the moment into the plan.
Eigen::VectorXd AcGridDynamics::metered_injection_mw() const {
    const int nb = sim_->bus_count();
    Eigen::VectorXd p(nb);
    std::vector<double> load(static_cast<std::size_t>(nb));
    std::vector<double> area_load(book_.area_numbers().size(), 0.0);
    for (int k = 0; k < nb; ++k) {
        const auto ku = static_cast<std::size_t>(k);
        load[ku] = sim_->load_mw(k);
        p[k] = renewable_mw_[ku] - load[ku] - sim_->shunt_mw(k);
        area_load[static_cast<std::size_t>(book_.bus_area(k))] += load[ku];
    }
    for (int k = 0; k < nb; ++k) {
        const auto a = static_cast<std::size_t>(book_.bus_area(k));
        if (area_load[a] > 0.0)
            p[k] -= loss_allowance_mw_[a] * load[static_cast<std::size_t>(k)] / area_load[a];
    }
    return p;
}

// Generation minus net interchange minus what the meters see, per area, now.
std::vector<double> AcGridDynamics::area_losses_mw() const {
    const int nb = sim_->bus_count();
    const std::vector<double> vpp = book_.injection_per_bus_mw();
    std::vector<double> losses(book_.area_numbers().size(), 0.0);
    for (int m = 0; m < machines(); ++m)
        losses[static_cast<std::size_t>(book_.machine_area(m))] += machine_pe_mw(m);
    for (int k = 0; k < nb; ++k) {
        const auto ku = static_cast<std::size_t>(k);
        losses[static_cast<std::size_t>(book_.bus_area(k))] +=
            vpp[ku] + renewable_mw_[ku] - sim_->load_mw(k) - sim_->shunt_mw(k);
    }
    for (std::size_t a = 0; a < losses.size(); ++a) losses[a] -= p_tie_mw(static_cast<int>(a));
    return losses;
}

std::vector<double> AcGridDynamics::branch_flows_mw() const {
    std::vector<double> f(case_.branches.size());
    for (std::size_t l = 0; l < f.size(); ++l) f[l] = sim_->branch_flow_mw(static_cast<int>(l));
    return f;
}

std::optional<std::pair<double, double>> AcGridDynamics::voltage_range_pu() const {
    double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
    for (int k = 0; k < sim_->bus_count(); ++k) {
        lo = std::min(lo, sim_->vm_pu(k));
        hi = std::max(hi, sim_->vm_pu(k));
    }
    return std::pair{lo, hi};
}

const grid::Generator& AcGridDynamics::machine_generator(int machine) const {
    return book_.machine_generator(case_, machine);
}

const std::string& AcGridDynamics::machine_name(int machine) const {
    return machine_generator(machine).name;
}

double AcGridDynamics::natural_bias_mw_per_hz(int area) const {
    double beta = 0.0;
    for (std::size_t m = 0; m < specs_.size(); ++m) {
        if (tripped_[m] || book_.machine_area(static_cast<int>(m)) != area) continue;
        const auto& g = case_.generators[static_cast<std::size_t>(specs_[m].generator)];
        beta += (1.0 / specs_[m].params.r_pu + specs_[m].params.d_pu) * g.mbase_mva;
    }
    return (beta + options_.load_damping * book_.area_load_mw(case_, area)) / options_.frequency_hz;
}

}  // namespace packetgrid::phasor
