// SPDX-License-Identifier: MIT
#include "packetgrid/report/run_figures.hpp"

#include <fmt/format.h>

#include "packetgrid/report/figures.hpp"

namespace packetgrid::report {

namespace {

void warn_unless(bool written, const std::string& name, const std::string& error) {
    if (!written) fmt::print(stderr, "warning: figure {} not written: {}\n", name, error);
}

// The paper's four panels need a grid, a battery and a PEM fleet.
void write_paper_panels(const sim::Scenario& sc,
                        const nlohmann::ordered_json& summary,
                        const std::filesystem::path& csv,
                        sim::OutputDir& out) {
    bool has_battery = false, has_fleet = false;
    for (const auto& v : sc.vpps)
        (v.kind == sim::VppKind::kBattery ? has_battery : has_fleet) = true;
    if (!sc.grid.enabled || !has_battery || !has_fleet) return;
    PaperPanels panels;
    panels.title = sc.name + " (" + sim::to_string(sc.controller) + ")";
    for (const auto& v : sc.vpps)
        (v.kind == sim::VppKind::kBattery ? panels.battery : panels.pem) = v.name;
    for (const auto& [name, g] : summary["generators"].items()) {
        panels.machines.push_back(name);
        panels.initial_mw.push_back(g["p_initial_mw"].get<double>());
    }
    std::string err;
    warn_unless(write_paper_panels_figure(csv, panels, out.stage("paper_panels.png"), &err),
                "paper_panels.png", err);
}

}  // namespace

void write_run_figures(const sim::Scenario& sc,
                       const nlohmann::ordered_json& summary,
                       const std::filesystem::path& csv,
                       sim::OutputDir& out) {
    if (!gnuplot_available()) {
        fmt::print(stderr, "warning: gnuplot not found; figures not written\n");
        return;
    }
    write_paper_panels(sc, summary, csv, out);
    for (const auto& v : sc.vpps) {
        std::string err;
        const std::string name = "vpp_" + v.name + "_tracking.png";
        warn_unless(write_vpp_tracking_figure(csv, v.name, out.stage(name),
                                              sc.name + ": VPP '" + v.name + "'", &err),
                    name, err);
        // A fleet reported by kind of device also gets its power split by kind.
        const auto& j = summary["vpp"][v.name];
        if (!j.contains("classes")) continue;
        std::vector<std::string> classes;
        for (const auto& [c, unused] : j["classes"].items()) classes.push_back(c);
        const std::string split = "vpp_" + v.name + "_classes.png";
        warn_unless(write_class_power_figure(
                        csv, v.name, classes, out.stage(split),
                        sc.name + ": VPP '" + v.name + "', power by kind of device", &err),
                    split, err);
    }
}

}  // namespace packetgrid::report
