// SPDX-License-Identifier: MIT
#include "packetgrid/sim/detail/timeseries.hpp"

namespace packetgrid::sim::detail {

namespace {

// The kinds of device a VPP's power is split into in the timeseries (none unless it reports
// by class).
std::vector<pem::DeviceClass> split_classes(const VppPort& v) {
    std::vector<pem::DeviceClass> out;
    if (v.classes() == nullptr) return out;
    for (int k = 0; k < pem::kDeviceClasses; ++k)
        if (v.classes()->count(static_cast<pem::DeviceClass>(k)) > 0)
            out.push_back(static_cast<pem::DeviceClass>(k));
    return out;
}

std::vector<CsvColumn> columns_for(const Scenario& sc,
                                   const grid::GridModel* g,
                                   const std::vector<VppPort>& vpps) {
    std::vector<CsvColumn> c{{"t_s", 3}};
    if (g) {
        c.push_back({"f_coi_hz", 7});
        for (int number : g->area_numbers()) {
            const std::string a = sc.area_name(number);
            c.push_back({"f_" + a + "_hz", 7});
            c.push_back({"ace_" + a + "_mw", 5});
            c.push_back({"p_tie_" + a + "_mw", 5});
        }
        for (int i = 0; i < g->machines(); ++i) {
            const std::string p = "gen_" + g->machine_name(i) + "_";
            for (const char* name : {"p_mw", "p_ref_mw", "p_m_mw"}) c.push_back({p + name, 5});
        }
        c.push_back({"load_mw", 5});
        c.push_back({"renewables_mw", 5});
        if (g->voltage_range_pu()) {  // an AC grid: its lowest and highest bus voltage
            c.push_back({"vm_min_pu", 6});
            c.push_back({"vm_max_pu", 6});
        }
    }
    for (const auto& port : vpps) {
        const VppSpec& v = port.spec();
        const std::string p = "vpp_" + v.name + "_";
        pem::VirtualBatteryReport::fields(
            [&](const char* key, auto, const pem::ReportFieldInfo& info) {
                if (info.timeseries_decimals != pem::ReportFieldInfo::kNotRecorded)
                    c.push_back({p + key, info.timeseries_decimals});
            });
        for (const pem::DeviceClass k : split_classes(port))
            c.push_back({p + pem::to_string(k) + "_p_mw", 6});
    }
    return c;
}

void append_report(std::vector<double>& row, const pem::VirtualBatteryReport& r) {
    pem::VirtualBatteryReport::fields(
        [&](const char*, auto member, const pem::ReportFieldInfo& info) {
            if (info.timeseries_decimals != pem::ReportFieldInfo::kNotRecorded)
                row.push_back(static_cast<double>(r.*member));
        });
}

}  // namespace

TimeseriesRecorder::TimeseriesRecorder(const std::filesystem::path& file,
                                       const Scenario& sc,
                                       const grid::GridModel* g,
                                       const std::vector<VppPort>& vpps)
    : csv_(file, columns_for(sc, g, vpps)) {}

void TimeseriesRecorder::record(double t_s,
                                const grid::GridModel* g,
                                const GridMetrics& metrics,
                                const std::vector<VppPort>& vpps) {
    row_.assign(1, t_s);
    if (g) {
        row_.push_back(g->f_coi_hz());
        for (int a = 0; a < static_cast<int>(g->area_numbers().size()); ++a) {
            row_.push_back(g->area_f_hz(a));
            row_.push_back(metrics.last_ace_mw(a));
            row_.push_back(g->p_tie_mw(a));
        }
        for (int m = 0; m < g->machines(); ++m) {
            row_.push_back(g->machine_pe_mw(m));
            row_.push_back(g->machine_p_ref_mw(m));
            row_.push_back(g->machine_pm_mw(m));
        }
        row_.push_back(g->load_mw());
        row_.push_back(g->renewables_mw());
        if (const auto v = g->voltage_range_pu()) {
            row_.push_back(v->first);
            row_.push_back(v->second);
        }
    }
    for (const auto& v : vpps) {
        append_report(row_, v.report());
        for (const pem::DeviceClass k : split_classes(v)) row_.push_back(v.classes()->of(k).p_mw);
    }
    csv_.write_row(row_);
}

}  // namespace packetgrid::sim::detail
