// SPDX-License-Identifier: MIT
#include "packetgrid/sim/engine.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <memory>

#include "packetgrid/core/sim_time.hpp"
#include "packetgrid/core/thread_pool.hpp"
#include "packetgrid/sim/csv_writer.hpp"
#include "packetgrid/sim/vpp_metrics.hpp"

namespace packetgrid::sim {

namespace {

// Each VPP's random streams get their own seed, so adding a VPP does not change another's.
std::uint64_t vpp_seed(std::uint64_t seed, std::size_t index) {
    return seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull * (index + 1);
}

std::vector<CsvColumn> columns_for(const Scenario& sc) {
    std::vector<CsvColumn> c{{"t_s", 3}};
    for (const auto& v : sc.vpps) {
        const std::string p = "vpp_" + v.name + "_";
        for (const char* name : {"p_mw", "p_ref_mw", "p_base_mw", "p_total_mw"})
            c.push_back({p + name, 6});
        c.push_back({p + "soc", 6});
        c.push_back({p + "e_mwh", 6});
        c.push_back({p + "p_ch_max_mw", 6});
        c.push_back({p + "p_dis_max_mw", 6});
        c.push_back({p + "ramp_ch_mw_per_s", 6});
        c.push_back({p + "ramp_dis_mw_per_s", 6});
        for (const char* name :
             {"requests", "grants", "devices_on", "opted_out", "optout_events", "qos_violations"})
            c.push_back({p + name, -1});
    }
    return c;
}

void append_row(std::vector<double>& row, const pem::VirtualBatteryReport& r) {
    row.insert(row.end(), {r.p_mw, r.p_ref_mw, r.p_base_mw, r.p_total_mw, r.soc, r.e_mwh,
                           r.p_ch_max_mw, r.p_dis_max_mw, r.ramp_ch_mw_per_s, r.ramp_dis_mw_per_s,
                           double(r.requests), double(r.grants), double(r.devices_on),
                           double(r.opted_out), double(r.optout_events), double(r.qos_violations)});
}

}  // namespace

RunResult run_scenario(const Scenario& sc, OutputDir& out, const RunOptions& options) {
    using clock = std::chrono::steady_clock;
    const auto wall_start = clock::now();
    auto wall_s = [&] { return std::chrono::duration<double>(clock::now() - wall_start).count(); };
    core::ThreadPool pool(options.threads);

    struct Vpp {
        std::unique_ptr<pem::FleetVpp> fleet;
        ReferenceSignal reference;
        VppMetrics metrics;
    };
    std::vector<Vpp> vpps;
    for (std::size_t i = 0; i < sc.vpps.size(); ++i) {
        const auto& spec = sc.vpps[i];
        const std::uint64_t seed = vpp_seed(sc.seed, i);
        auto fleet = std::make_unique<pem::FleetVpp>(spec.vpp, seed, &pool);
        const auto n = fleet->fleet().size();
        vpps.push_back({std::move(fleet), ReferenceSignal(spec.reference, seed),
                        VppMetrics(n, sc.device_step_s)});
    }
    for (std::size_t i = 0; i < vpps.size(); ++i) {
        if (options.progress)
            fmt::print(stderr, "[{}] burn-in of vpp '{}': {} devices, {:.1f} h uncoordinated\n",
                       sc.name, sc.vpps[i].name, vpps[i].fleet->fleet().size(),
                       sc.vpps[i].vpp.fleet.burn_in_h);
        vpps[i].fleet->burn_in();
    }

    RunResult result;
    result.timeseries = out.stage("timeseries.csv");
    CsvWriter csv(result.timeseries, columns_for(sc));
    const core::SimTime dt = core::SimTime::from_seconds(sc.device_step_s);
    const std::int64_t steps = core::steps_per(core::SimTime::from_seconds(sc.duration_s), dt);
    const std::int64_t record_every =
        core::steps_per(core::SimTime::from_seconds(sc.record_period_s), dt);
    const auto burn_wall_s = wall_s();
    std::int64_t next_progress = 1;
    std::vector<double> row;
    for (std::int64_t k = 0; k < steps; ++k) {
        const double t_start_s = (k * dt).seconds();
        const double t_end_s = ((k + 1) * dt).seconds();
        for (auto& v : vpps) {
            const auto& r = v.fleet->step(v.reference.at(t_start_s));
            v.metrics.add(r, t_end_s);
        }
        if ((k + 1) % record_every == 0) {
            row.assign(1, t_end_s);
            for (auto& v : vpps) append_row(row, v.fleet->report());
            csv.write_row(row);
        }
        if (options.progress && (k + 1) * 10 >= next_progress * steps) {
            fmt::print(stderr, "[{}] t = {:.0f} / {:.0f} s ({}%), wall {:.1f} s\n", sc.name,
                       t_end_s, sc.duration_s, next_progress * 10, wall_s());
            ++next_progress;
        }
    }
    csv.close();

    nlohmann::ordered_json& s = result.summary;
    s["scenario"] = sc.name;
    s["controller"] = "reference";
    s["seed"] = sc.seed;
    s["duration_s"] = sc.duration_s;
    s["device_step_s"] = sc.device_step_s;
    for (std::size_t i = 0; i < vpps.size(); ++i) {
        auto j = vpps[i].metrics.to_json();
        j["devices"] = vpps[i].fleet->fleet().size();
        j["coordinator"] = pem::to_string(sc.vpps[i].vpp.coordinator.rule);
        j["offer_mw"] = sc.vpps[i].vpp.offer_mw;
        s["vpp"][sc.vpps[i].name] = j;
    }
    // Wall-clock values: the only keys that may differ between two runs of one scenario.
    s["wall_s"] = wall_s();
    s["burn_in_wall_s"] = burn_wall_s;
    out.write_text("summary.json", s.dump(2) + "\n");
    out.write_text("scenario.resolved.toml", resolved_toml(sc));
    return result;
}

}  // namespace packetgrid::sim
