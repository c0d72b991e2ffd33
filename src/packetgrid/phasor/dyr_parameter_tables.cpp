// SPDX-License-Identifier: MIT
// The parameter tables of docs/dynamics.md, generated from the models' field lists, so that
// the page cannot drift from what the binder reads.
#include <fmt/format.h>

#include <string>
#include <utility>

#include "packetgrid/phasor/dynamic_models.hpp"

namespace packetgrid::phasor {

namespace {

// A field-list visitor that writes a table row per parameter, in DYR order.
class ParamTable {
  public:
    void operator()(const char* name,
                    double&,
                    const core::FieldInfo& info,
                    ParamRule rule = ParamRule::kAny) {
        const std::string rule_cell =
            rule == ParamRule::kAny ? std::string() : fmt::format("`{}`", rule_text(rule));
        rows_ += fmt::format("| {} | `{}` | {} | {} | {} |\n", ++position_, name, info.unit,
                             rule_cell, info.doc);
    }
    const std::string& rows() const { return rows_; }

  private:
    int position_ = 0;
    std::string rows_;
};

template <class Model>
std::string model_table() {
    if constexpr (Model::kDyrNames.empty()) {
        return {};
    } else {
        Model m;
        ParamTable table;
        m.visit(table);
        return fmt::format(
            "### {}\n\n| # | parameter | unit | rule | meaning |\n"
            "| --- | --- | --- | --- | --- |\n{}\n",
            fmt::join(Model::kDyrNames, ", "), table.rows());
    }
}

template <class Variant>
std::string variant_tables() {
    return [&]<std::size_t... I>(std::index_sequence<I...>) {
        return (model_table<std::variant_alternative_t<I, Variant>>() + ...);
    }
    (std::make_index_sequence<std::variant_size_v<Variant>>{});
}

}  // namespace

std::string dyr_parameter_tables() {
    return variant_tables<MachineModel>() + variant_tables<ExciterModel>() +
           variant_tables<GovernorModel>();
}

}  // namespace packetgrid::phasor
