// SPDX-License-Identifier: MIT
// The key tables of docs/scenario.md, generated from the field lists (core/fields.hpp).
#include <fmt/format.h>

#include <string>
#include <vector>

#include "packetgrid/sim/scenario.hpp"

namespace packetgrid::sim {

namespace {

std::string cell(std::string text) {
    std::string out;
    for (char c : text) {
        if (c == '|') out += '\\';
        out += c;
    }
    return out;
}

std::string default_text(double v) {
    return fmt::format("{}", v);
}
std::string default_text(int v) {
    return std::to_string(v);
}
std::string default_text(std::int64_t v) {
    return std::to_string(v);
}
std::string default_text(std::uint64_t v) {
    return std::to_string(v);
}
std::string default_text(bool v) {
    return v ? "true" : "false";
}
std::string default_text(const std::string& v) {
    return v.empty() ? std::string() : fmt::format("\"{}\"", v);
}
template <class T>
std::string default_text(const std::vector<T>& v) {
    if (v.empty()) return "[]";
    if (v.size() > 4) return fmt::format("{} values", v.size());
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) {
        if constexpr (std::is_arithmetic_v<T>) s.append(i ? ", " : "").append(default_text(v[i]));
    }
    return s + "]";
}

// Collects a struct's keys, with the defaults of a default-constructed one.
class KeyTable {
  public:
    template <class T>
    void operator()(const char* key, T& value, const core::FieldInfo& info) {
        rows_.push_back({key, info.unit, default_text(value), "", info.doc});
    }
    template <class E>
    void operator()(const char* key,
                    E& value,
                    const core::FieldInfo& info,
                    core::EnumNames<E> names) {
        rows_.push_back({key, info.unit, fmt::format("\"{}\"", core::enum_name(names, value)),
                         fmt::format("one of {}", core::enum_choices(names)), info.doc});
    }
    template <class T>
    void rule(const char* key, const T&, bool, const char* text) {
        for (auto& r : rows_)
            if (r.key == key) r.rule.append(r.rule.empty() ? "" : "; ").append(text);
    }
    std::string markdown(const std::string& title) const {
        std::string md =
            fmt::format("### {}\n\n| key | unit | default | rule | meaning |\n", title);
        md += "| --- | --- | --- | --- | --- |\n";
        for (const auto& r : rows_)
            md += fmt::format(
                "| `{}` | {} | {} | {} | {} |\n", r.key, cell(r.unit), cell(r.default_value),
                r.rule.empty() ? std::string() : fmt::format("`{}`", cell(r.rule)), cell(r.doc));
        md.push_back('\n');
        return md;
    }

  private:
    struct Row {
        std::string key, unit, default_value, rule, doc;
    };
    std::vector<Row> rows_;
};

template <class... T>
std::string table(const std::string& title, T... defaults) {
    KeyTable k;
    (defaults.visit(k), ...);
    return k.markdown(title);
}

}  // namespace

std::string scenario_key_tables() {
    std::string md;
    md += table("Top level", Scenario{});
    md += table("`[[vpp]]`, every kind", VppSpec{});
    md += table("`[[vpp]]` with `kind = \"fleet\"`", pem::FleetVppOptions{}, pem::FleetOptions{});
    md += table("`[vpp.coordinator]`", pem::CoordinatorOptions{});
    md += table("`[vpp.pem]`", pem::PemOptions{});
    md += table("`[[vpp.devices]]` with `type = \"water_heater\"`", pem::WaterHeaterOptions{});
    md += table("`[[vpp.devices]]` with `type = \"battery\"`", pem::BatteryOptions{});
    md += table("`[[vpp.devices]]` with `type = \"heat_pump\"`", pem::HeatPumpOptions{});
    md += table("`[[vpp.devices]]` with `type = \"ev_charger\"`", pem::EvChargerOptions{});
    md += table("`[vpp.reference]`", ReferenceOptions{});
    md += table("`[[vpp]]` with `kind = \"battery\"`", pem::GridBatteryOptions{});
    md += table("`[grid]`", GridSpec{});
    md += table("`[[grid.machine]]`", NamedMachine{});
    md += table("`[[grid.area]]`", AreaSpec{});
    md += table("`[agc]`", AgcSpec{});
    md += table("`[[agc.area]]`", control::AreaAgcOptions{});
    md += table("`[[agc.area.participant]]`", control::AgcParticipant{});
    md += table("`[mpc]`", MpcSpec{});
    md += table("`[[event]]`", EventSpec{});
    return md;
}

}  // namespace packetgrid::sim
