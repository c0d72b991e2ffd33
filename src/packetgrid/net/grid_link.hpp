// SPDX-License-Identifier: MIT
#pragma once
// The grid process's end of /ws/grid (grid_protocol.hpp), and the VPPs it stands for.
//
// GridLink owns one WebSocket to the VPP server (or to the bridge in front of it) on its own
// network thread: the grid loop never waits on a socket except where lockstep asks it to.
// RemoteVpp is a pem::Vpp whose periods are run by the server and its devices: in lockstep
// step() sends the reference and waits for the state of the period it asked for; otherwise
// it sends the reference and returns the latest state the server published.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "packetgrid/net/grid_protocol.hpp"
#include "packetgrid/pem/vpp.hpp"

namespace packetgrid::net {

struct GridLinkOptions {
    std::string host = "127.0.0.1";
    std::uint16_t port = 8750;
    std::string token;  ///< the server's operator token
    /// Connect, handshake, and the longest wait for a state in lockstep, seconds.
    double timeout_s = 30.0;
    bool is_valid(std::string* why) const;
};

class GridLink {
  public:
    /// Connects and says hello; throws core::IoError (naming the address) if the server
    /// cannot be reached, refuses or does not answer within the timeout.
    explicit GridLink(const GridLinkOptions& options);
    ~GridLink();
    GridLink(const GridLink&) = delete;
    GridLink& operator=(const GridLink&) = delete;

    bool lockstep() const;
    const std::vector<std::string>& vpps() const;
    void send_reference(const std::string& vpp, std::int64_t step, double p_ref_mw);
    /// The state of `vpp` for step `step` or later, waiting for it up to the timeout;
    /// throws core::IoError on timeout or a broken link.
    GridServerMessage wait_state(const std::string& vpp, std::int64_t step);
    /// The latest state of `vpp`; false if none came yet.
    bool latest_state(const std::string& vpp, GridServerMessage* out);
    /// Operator commands forwarded by the server since the last call (JSON texts).
    std::vector<std::string> take_commands();

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// A fleet VPP run by the VPP server and its devices, seen from the grid process.
class RemoteVpp final : public pem::Vpp {
  public:
    /// `devices` is what the grid side reports (the scenario's count; the server's state
    /// carries no device list).
    RemoteVpp(GridLink& link, std::string name, double period_s, std::int64_t devices);
    /// Waits for the server's first state (the devices' state at t = 0, after their burn-in).
    void burn_in() override;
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
