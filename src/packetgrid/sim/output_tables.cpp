// SPDX-License-Identifier: MIT
// The output tables of docs/scenario.md ("The VPP report", "summary.json per VPP"),
// generated from the field lists: pem::VirtualBatteryReport::fields and VppMetrics::figures.
#include <fmt/format.h>

#include <string>

#include "packetgrid/pem/virtual_battery.hpp"
#include "packetgrid/sim/scenario.hpp"
#include "packetgrid/sim/vpp_metrics.hpp"

namespace packetgrid::sim {

namespace {
// A table cell's text, its pipes escaped.
std::string cell(std::string_view text) {
    std::string out;
    for (const char c : text) {
        if (c == '|') out += '\\';
        out += c;
    }
    return out;
}
}  // namespace

std::string output_field_tables() {
    std::string md =
        "### The VPP report\n\n"
        "Every period's report, as the grid protocol carries it (`vpp_state`), the Python "
        "`Report` has it and the dashboard reads it; the columns `vpp_<name>_<key>` of "
        "timeseries.csv in this order.\n\n"
        "| key | unit | timeseries column | live sample | meaning |\n"
        "| --- | --- | --- | --- | --- |\n";
    pem::VirtualBatteryReport::fields([&](const char* key, auto, const pem::ReportFieldInfo& info) {
        const int d = info.timeseries_decimals;
        const std::string column = d == pem::ReportFieldInfo::kNotRecorded ? "-"
                                   : d == pem::ReportFieldInfo::kCount
                                       ? "integer"
                                       : fmt::format("{} decimals", d);
        md += fmt::format("| `{}` | {} | {} | {} | {} |\n", key, info.unit, column,
                          info.live ? "yes" : "-", cell(info.doc));
    });
    md +=
        "\n### summary.json per VPP\n\n"
        "`vpp.<name>` holds these figures of the run, then `kind`, `devices` and, for a fleet, "
        "`coordinator` and `offer_mw` (and `classes` by kind of device: "
        R"x(docs/design.md, "Outputs").)x"
        "\n\n"
        "| key | unit | meaning |\n| --- | --- | --- |\n";
    VppMetrics(0, 1.0).figures([&](const char* key, const char* unit, const char* doc, auto) {
        md += fmt::format("| `{}` | {} | {} |\n", key, unit, cell(doc));
    });
    return md;
}

}  // namespace packetgrid::sim
