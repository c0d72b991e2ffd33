// SPDX-License-Identifier: MIT
#include "packetgrid/phasor/dynamic_models.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <map>
#include <optional>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::phasor {

namespace {

[[noreturn]] void refuse(const std::string& file, const DyrRecord& r, const std::string& what) {
    throw core::ConfigError(fmt::format("{}:{}: {} at bus {} machine '{}': {}", file, r.line,
                                        r.model, r.bus, r.id, what));
}

// A field-list visitor that counts a model's parameters.
struct ParamCount {
    std::size_t n = 0;
    void operator()(const char*, double&, const core::FieldInfo&, ParamRule = ParamRule::kAny) {
        ++n;
    }
};

// A field-list visitor that reads a record's parameters in DYR order into the model,
// refusing the first that breaks its rule.
class ParamReader {
  public:
    ParamReader(const DyrRecord& r, const std::string& file) : r_(r), file_(file) {}
    void operator()(const char* name,
                    double& field,
                    const core::FieldInfo&,
                    ParamRule rule = ParamRule::kAny) {
        const double v = r_.params[k_++];
        if (!obeys(v, rule))
            refuse(file_, r_,
                   fmt::format("{} = {} violates {} {}", name, v, name, rule_text(rule)));
        field = v;
    }

  private:
    const DyrRecord& r_;
    const std::string& file_;
    std::size_t k_ = 0;
};

template <class Model>
bool names_model(const std::string& dyr_name) {
    return std::find(Model::kDyrNames.begin(), Model::kDyrNames.end(), dyr_name) !=
           Model::kDyrNames.end();
}

// Whether a model of `Variant` reads the record `dyr_name`.
template <class Variant>
bool reads(const std::string& dyr_name) {
    return [&]<std::size_t... I>(std::index_sequence<I...>) {
        return (names_model<std::variant_alternative_t<I, Variant>>(dyr_name) || ...);
    }
    (std::make_index_sequence<std::variant_size_v<Variant>>{});
}

// The record read into `Model` through its field list, with its rules checked.
template <class Model>
Model read_params(const DyrRecord& r, const std::string& file, const DyrSite& site) {
    Model m;
    ParamCount count;
    m.visit(count);
    if (r.params.size() != count.n)
        refuse(file, r,
               fmt::format("has {} parameters; {} takes {}", r.params.size(), r.model, count.n));
    ParamReader reader(r, file);
    m.visit(reader);
    if (const char* broken = m.broken_rule(site)) refuse(file, r, broken);
    return m;
}

// The record read into the alternative of `Variant` that names it (reads<Variant> holds).
template <class Variant>
Variant read_model(const DyrRecord& r, const std::string& file, const DyrSite& site) {
    std::optional<Variant> out;
    auto try_read = [&]<class Model>(std::type_identity<Model>) {
        if constexpr (!Model::kDyrNames.empty())
            if (!out && names_model<Model>(r.model)) out = read_params<Model>(r, file, site);
    };
    [&]<std::size_t... I>(std::index_sequence<I...>) {
        (try_read(std::type_identity<std::variant_alternative_t<I, Variant>>{}), ...);
    }
    (std::make_index_sequence<std::variant_size_v<Variant>>{});
    return *out;
}

template <class Variant>
void append_dyr_names(std::vector<std::string>& names) {
    [&]<std::size_t... I>(std::index_sequence<I...>) {
        (names.insert(names.end(), std::variant_alternative_t<I, Variant>::kDyrNames.begin(),
                      std::variant_alternative_t<I, Variant>::kDyrNames.end()),
         ...);
    }
    (std::make_index_sequence<std::variant_size_v<Variant>>{});
}

// The binding of one DYR file to one case, a step per kind of record.
class Binder {
  public:
    Binder(const grid::Case& c, const DyrFile& dyr, const DynamicModelOptions& options)
        : c_(c), dyr_(dyr), file_(dyr.source.string()), options_(options) {
        out_.static_generators = options.static_generators;
        for (std::size_t g = 0; g < c.generators.size(); ++g)
            if (c.generators[g].in_service)
                gen_of_.emplace(std::pair{c.generators[g].bus, c.generators[g].id},
                                static_cast<int>(g));
    }

    DynamicModels bind() {
        // Machines first, so exciter and governor records may come before their machine's.
        for (const DyrRecord& r : dyr_.records)
            if (reads<MachineModel>(r.model)) bind_machine(r);
        for (const DyrRecord& r : dyr_.records)
            if (!reads<MachineModel>(r.model)) bind_control(r);
        require_every_machine();
        for (const DyrToggle& t : dyr_.toggles) bind_toggle(t);
        return std::move(out_);
    }

  private:
    int generator(const DyrRecord& r) const {
        const auto it = gen_of_.find({r.bus, r.id});
        if (it == gen_of_.end())
            refuse(file_, r,
                   fmt::format("no in-service generator of {} has bus {} and id '{}'",
                               c_.source.string(), r.bus, r.id));
        return it->second;
    }
    DyrSite site(const DyrRecord& r, int g) const {
        return {r.bus, c_.generators[static_cast<std::size_t>(g)]};
    }

    void bind_machine(const DyrRecord& r) {
        const int g = generator(r);
        if (plant_of_.count(g)) refuse(file_, r, "the generator already has a machine model");
        PlantModel p;
        p.generator = g;
        p.name = fmt::format("{}_{}", r.bus, r.id);
        p.line = r.line;
        p.machine = read_model<MachineModel>(r, file_, site(r, g));
        plant_of_[g] = static_cast<int>(out_.plants.size());
        out_.plants.push_back(std::move(p));
    }

    // An exciter or governor record onto its machine's plant; another record is refused or,
    // with skip_unsupported, dropped with a warning.
    void bind_control(const DyrRecord& r) {
        const bool exciter = reads<ExciterModel>(r.model);
        const bool governor = reads<GovernorModel>(r.model);
        if (!exciter && !governor) {
            skip_unsupported(r);
            return;
        }
        const int g = generator(r);
        const auto it = plant_of_.find(g);
        if (it == plant_of_.end())
            refuse(file_, r, "the generator has no machine model (GENROU, GENCLS)");
        PlantModel& p = out_.plants[static_cast<std::size_t>(it->second)];
        if (exciter) {
            const bool field_winding =
                std::visit([](const auto& m) { return m.kHasFieldWinding; }, p.machine);
            if (!field_winding)
                refuse(file_, r,
                       "a classical machine (GENCLS) has no field winding for an exciter");
            if (!std::holds_alternative<NoExciter>(p.exciter))
                refuse(file_, r, "the machine already has an exciter");
            p.exciter_line = r.line;
            p.exciter = read_model<ExciterModel>(r, file_, site(r, g));
        } else {
            if (!std::holds_alternative<NoGovernor>(p.governor))
                refuse(file_, r, "the machine already has a governor");
            p.governor_line = r.line;
            p.governor = read_model<GovernorModel>(r, file_, site(r, g));
        }
    }

    void skip_unsupported(const DyrRecord& r) {
        if (!options_.skip_unsupported)
            refuse(file_, r,
                   fmt::format("model {} is not supported (supported: {}); --skip-unsupported "
                               "runs without it",
                               r.model, fmt::join(supported_dyr_models(), ", ")));
        out_.warnings.push_back(
            fmt::format("{}:{}: {} at bus {} machine '{}' skipped (not "
                        "supported)",
                        file_, r.line, r.model, r.bus, r.id));
    }

    // A transient simulation needs every source's dynamics.
    void require_every_machine() const {
        const std::vector<int>& fixed = out_.static_generators;
        for (std::size_t g = 0; g < c_.generators.size(); ++g)
            if (c_.generators[g].in_service && !plant_of_.count(static_cast<int>(g)) &&
                std::find(fixed.begin(), fixed.end(), static_cast<int>(g)) == fixed.end())
                throw core::ConfigError(fmt::format(
                    "{}: generator at bus {} id '{}' ({}) has no machine model in the DYR file",
                    file_, c_.generators[g].bus, c_.generators[g].id,
                    c_.where(c_.generators[g].line)));
    }

    // ANDES's Toggle of a line: Line_K, K the branch's row from 0.
    void bind_toggle(const DyrToggle& t) {
        const std::string prefix = "Line_";
        const bool line_model = t.model == "Line" || t.model == "LINE";
        int k = -1;
        if (line_model && t.device.rfind(prefix, 0) == 0) {
            try {
                k = std::stoi(t.device.substr(prefix.size()));
            } catch (const std::exception&) {
                k = -1;
            }
        }
        if (k < 0 || k >= static_cast<int>(c_.branches.size()))
            throw core::ConfigError(fmt::format(
                "{}:{}: Toggle of '{} {}': only lines Line_0 .. Line_{} (case order) can be "
                "toggled",
                file_, t.line, t.model, t.device, c_.branches.size() - 1));
        if (!(t.t_s > 0.0))
            throw core::ConfigError(fmt::format(
                "{}:{}: Toggle at t = {} s; events must come after t = 0", file_, t.line, t.t_s));
        out_.toggles.push_back({t.t_s, k, t.line});
    }

    const grid::Case& c_;
    const DyrFile& dyr_;
    const std::string file_;
    const DynamicModelOptions& options_;
    DynamicModels out_;
    std::map<std::pair<int, std::string>, int> gen_of_;  // (bus, id) -> generator row
    std::map<int, int> plant_of_;                        // generator row -> plant
};

}  // namespace

std::vector<std::string> supported_dyr_models() {
    std::vector<std::string> names;
    append_dyr_names<MachineModel>(names);
    append_dyr_names<ExciterModel>(names);
    append_dyr_names<GovernorModel>(names);
    return names;
}

DynamicModels bind_dynamic_models(const grid::Case& c,
                                  const DyrFile& dyr,
                                  const DynamicModelOptions& options) {
    return Binder(c, dyr, options).bind();
}

}  // namespace packetgrid::phasor
