// SPDX-License-Identifier: MIT
#include "packetgrid/hil/grid_side.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/grid_link.hpp"
#include "packetgrid/sim/pacer.hpp"

namespace packetgrid::hil {

using net::GridLink;
using net::GridLinkOptions;
using net::RemoteVpp;

namespace {

GridLinkOptions link_options(const GridSideOptions& o) {
    GridLinkOptions l;
    l.token = o.grid_token;
    try {
        l.server = net::parse_endpoint(o.vpp_server);
    } catch (const core::ConfigError& e) {
        throw core::ConfigError(std::string("--vpp-server: ") + e.what());
    }
    l.server.ca_file = o.ca_file;
    return l;
}

std::vector<sim::RunOptions::ReceivedCommand> parsed_commands(GridLink& link) {
    std::vector<sim::RunOptions::ReceivedCommand> out;
    for (auto& text : link.take_commands()) {
        sim::RunOptions::ReceivedCommand c;
        std::string why;
        if (!sim::parse_operator_command(text, &c.command, &why)) {
            fmt::print(stderr, "warning: operator command {} ignored: {}\n", text, why);
            continue;
        }
        c.text = std::move(text);
        out.push_back(std::move(c));
    }
    return out;
}

// The engine's live samples to the server's dashboard: at most one per 50 ms of wall time (a
// lockstep run goes far faster than real time, and 20 Hz is twice what the page draws); the
// events of a sample not sent ride with the next one, so no operator's acknowledgement is
// lost.
class LiveForwarder {
  public:
    explicit LiveForwarder(GridLink& link) : link_(link) {}
    void offer(nlohmann::ordered_json sample) {
        for (auto& e : sample["events"]) pending_.push_back(std::move(e));
        const auto now = std::chrono::steady_clock::now();
        if (now - sent_ < std::chrono::milliseconds(50)) return;
        sent_ = now;
        sample["events"] = std::move(pending_);
        pending_ = nlohmann::ordered_json::array();
        link_.send_live(
            sample.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace));
    }

  private:
    GridLink& link_;
    nlohmann::ordered_json pending_ = nlohmann::ordered_json::array();
    std::chrono::steady_clock::time_point sent_{};
};

}  // namespace

struct GridSide::Impl {
    std::unique_ptr<GridLink> link;
    std::unique_ptr<LiveForwarder> live;
    std::unique_ptr<sim::Pacer> pacer;
};

GridSide::GridSide(const GridSideOptions& o, const sim::Scenario& sc, sim::RunOptions& run)
    : impl_(std::make_unique<Impl>()) {
    if (o.speed != 0.0 && !core::is_valid_speed(o.speed))
        throw core::ConfigError(
            fmt::format("--speed {} violates 0 < speed <= {}", o.speed, core::kMaxSpeed));
    if (!o.vpp_server.empty()) {
        impl_->link = std::make_unique<GridLink>(link_options(o));
        GridLink* link = impl_->link.get();
        for (const auto& v : sc.vpps)
            if (v.kind == sim::VppKind::kFleet &&
                std::find(link->vpps().begin(), link->vpps().end(), v.name) == link->vpps().end())
                throw core::ConfigError(
                    fmt::format("the VPP server does not run the scenario's VPP '{}'", v.name));
        run.poll_commands = [link] { return parsed_commands(*link); };
        impl_->live = std::make_unique<LiveForwarder>(*link);
        run.on_live_sample = [live = impl_->live.get()](nlohmann::ordered_json sample) {
            live->offer(std::move(sample));
        };
        run.live_period_s = 0.05;
        run.make_fleet_vpp = [link](std::size_t, const sim::VppSpec& spec) {
            return std::make_unique<RemoteVpp>(*link, spec.name, spec.vpp.fleet.device_step_s,
                                               spec.vpp.fleet.device_count());
        };
    }
    if (o.speed > 0.0) {
        impl_->pacer = std::make_unique<sim::Pacer>(
            o.speed, sc.grid.enabled ? sc.grid.options.step_s : sc.device_step_s);
        sim::Pacer* pacer = impl_->pacer.get();
        run.mpc_off_thread = true;  // the grid loop never waits for a solve
        run.before_grid_step = [pacer](std::int64_t, double t_s) { pacer->before_frame(t_s); };
        run.finish_summary = [pacer](nlohmann::ordered_json& s) {
            s["realtime"] = pacer->summary();
        };
    }
}

GridSide::~GridSide() = default;

}  // namespace packetgrid::hil
