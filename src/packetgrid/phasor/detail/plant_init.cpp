// SPDX-License-Identifier: MIT
#include "packetgrid/phasor/detail/plant_init.hpp"

#include <fmt/format.h>

#include <span>
#include <string_view>

namespace packetgrid::phasor::detail {

namespace {

// Appends a model's states (their time constants) and its anti-windup limits to the plant.
template <class Model>
void append_states(CompiledPlant& p, const Model& model) {
    const auto t = model.time_constants_s();
    static_assert(std::tuple_size_v<decltype(t)> == Model::kStateNames.size(),
                  "a time constant per state");
    const int first = p.n_states;
    for (double t_s : t) p.t_const[static_cast<std::size_t>(p.n_states++)] = t_s;
    for (const WindupLimit& w : model.windup_limits())
        p.windup[static_cast<std::size_t>(p.n_windup++)] = {first + w.state, w.lo, w.hi};
}

template <class Model>
std::string model_state_name(const Model&, int k) {
    const std::span<const char* const> names(Model::kStateNames);
    return fmt::format("{}.{}", Model::kName, names[static_cast<std::size_t>(k)]);
}

}  // namespace

CompiledPlant compile_plant(const PlantModel& model, const grid::Case& c, double frequency_hz) {
    CompiledPlant p;
    p.model = model;
    const grid::Generator& gen = c.generators[static_cast<std::size_t>(model.generator)];
    p.bus = c.bus_index(gen.bus);
    p.scale = gen.mbase_mva / c.base_mva;
    const PlantContext at{gen, frequency_hz, p.model.name};
    std::visit(
        [&](auto& machine) {
            machine.compile(at);
            p.two_h_s = machine.inertia_2h_s();
            append_states(p, machine);
        },
        p.model.machine);
    p.exciter_first = p.n_states;
    std::visit(
        [&](auto& exciter) {
            exciter.compile(at);
            append_states(p, exciter);
        },
        p.model.exciter);
    p.governor_first = p.n_states;
    std::visit(
        [&](auto& governor) {
            governor.compile(at);
            append_states(p, governor);
        },
        p.model.governor);
    return p;
}

void initialize_plant(CompiledPlant& p, Complex v, Complex s, double* x) {
    // Terminal current on the machine base.
    const TerminalState at{v, s, p.scale, std::conj(s / p.scale / v)};
    PlantModel& m = p.model;
    const MachineSetpoint set = std::visit(
        [&](auto& machine) {
            return machine.initialize(at, x, {m.name, m.line, machine.kName});
        },
        m.machine);
    std::visit(
        [&](auto& exciter) {
            exciter.initialize(set.vf, set.ifd, std::abs(v), x + p.exciter_first,
                               {m.name, m.exciter_line, exciter.kName});
        },
        m.exciter);
    std::visit(
        [&](auto& governor) {
            governor.initialize(set.tm, x + p.governor_first,
                                {m.name, m.governor_line, governor.kName});
        },
        m.governor);
}

std::string state_name(const CompiledPlant& p, int k) {
    auto name = [](int j) { return [j](const auto& model) { return model_state_name(model, j); }; };
    if (k < p.exciter_first) return std::visit(name(k), p.model.machine);
    if (k < p.governor_first) return std::visit(name(k - p.exciter_first), p.model.exciter);
    return std::visit(name(k - p.governor_first), p.model.governor);
}

}  // namespace packetgrid::phasor::detail
