// SPDX-License-Identifier: MIT
#pragma once
// The grid process's end of /ws/grid (grid_protocol.hpp), and the VPPs it stands for.
//
// GridLink speaks the grid protocol over a GridTransport: in a run, one WebSocket to the VPP
// server (or to the bridge in front of it) with its own network thread, so the grid loop
// never waits on a socket except where lockstep asks it to; in tests, an in-memory peer.
// RemoteVpp is a pem::Vpp whose periods are run by the server and its devices.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/endpoint.hpp"
#include "packetgrid/net/grid_protocol.hpp"
#include "packetgrid/pem/vpp.hpp"

namespace packetgrid::net {

struct GridLinkOptions {
    /// The server's /ws/grid (or the bridge's): ws:// or wss:// with its CA.
    Endpoint server;
    std::string token;  ///< the grid credential
    /// Connect, handshake, and the longest wait for a state in lockstep, seconds.
    double timeout_s = 30.0;
    bool is_valid(core::Refusal* why = nullptr) const;
};

/// What carries the grid protocol's text frames for a GridLink.
class GridTransport {
  public:
    virtual ~GridTransport() = default;
    /// Starts delivery: `on_frame` for every frame received, `on_failure` once when the
    /// transport breaks (both called on the transport's own thread).
    virtual void start(std::function<void(std::string)> on_frame,
                       std::function<void(std::string)> on_failure) = 0;
    /// Queues one frame; callable from any thread.
    virtual void send(std::string frame) = 0;
    /// Where it leads, for messages ("ws://127.0.0.1:8750/ws/grid").
    virtual const std::string& where() const = 0;
};

/// Connects a WebSocket (over TLS for wss) to /ws/grid at options.server; throws
/// core::IoError (naming the address) if the server cannot be reached, its certificate does
/// not verify, or the handshake fails within the timeout.
std::unique_ptr<GridTransport> connect_grid_websocket(const GridLinkOptions& options);

class GridLink {
  public:
    /// Connects a WebSocket (connect_grid_websocket) and says hello.
    explicit GridLink(const GridLinkOptions& options);
    /// Says hello over `transport` and waits for the welcome; throws core::IoError if the
    /// peer refuses or does not answer within options.timeout_s.
    GridLink(std::unique_ptr<GridTransport> transport, const GridLinkOptions& options);
    ~GridLink();
    GridLink(const GridLink&) = delete;
    GridLink& operator=(const GridLink&) = delete;

    bool lockstep() const;
    const std::vector<std::string>& vpps() const;
    void send_reference(const std::string& vpp, std::int64_t step, double p_ref_mw);
    /// The engine's live sample (a JSON object as text) for the server's dashboard.
    void send_live(std::string_view sample_json);
    /// The state of `vpp` for step `step` or later, waiting for it up to the timeout;
    /// throws core::IoError on timeout or a broken link.
    GridServerMessage wait_state(const std::string& vpp, std::int64_t step);
    /// Lockstep: the state of `vpp` for `step` or later, or the state of `step - 1`
    /// published again (a server started again lost the reference that answered it), which
    /// ever comes first; `published` is the count of the VPP's states seen before, as
    /// publications() gave it.
    GridServerMessage wait_next_state(const std::string& vpp,
                                      std::int64_t step,
                                      std::uint64_t published);
    /// How many states of `vpp` have come.
    std::uint64_t publications(const std::string& vpp);
    /// The latest state of `vpp`; false if none came yet. Throws core::IoError once the
    /// link is broken.
    bool latest_state(const std::string& vpp, GridServerMessage* out);
    /// Operator commands forwarded by the server since the last call (JSON texts).
    std::vector<std::string> take_commands();

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// A fleet VPP run by the VPP server and its devices, seen from the grid process.
///
/// Lockstep: step() sends the reference for the period that starts after the last state
/// received and waits for that period's state, so the report is the one the in-process
/// FleetVpp would give.
///
/// Online (paced runs): step() sends the reference and returns at once with the latest state
/// the server has published, so the report lags. Its power is that of the server's last
/// finished period, which ended up to one period (plus the link's latency) before now; its
/// p_ref_mw is the reference the server latched at that period's start, the last one that
/// reached it before then (a reference sent now shows in a report a period or more later).
class RemoteVpp final : public pem::Vpp {
  public:
    /// `devices` is what the grid side reports (the scenario's count; the server's state
    /// carries no device list).
    RemoteVpp(GridLink& link, std::string name, double period_s, std::int64_t devices);
    /// Waits for the server's first state (the devices' state at t = 0, after their burn-in).
    void burn_in(const std::atomic<bool>* stop = nullptr) override;
    double period_s() const override { return period_s_; }
    const pem::VirtualBatteryReport& step(double p_ref_mw) override;
    const pem::VirtualBatteryReport& report() const override { return report_; }
    std::int64_t devices() const override { return devices_; }

  private:
    GridLink& link_;
    std::string name_;
    double period_s_;
    std::int64_t devices_;
    std::int64_t step_ = -1;  // the step of the state last received
    pem::VirtualBatteryReport report_;
};

}  // namespace packetgrid::net
