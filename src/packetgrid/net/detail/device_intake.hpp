// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: what every hub that holds devices does with their messages
// before its policy decides (docs/security.md, "What a device may report"): the credential
// and registration of a hello, the connection, revocation, rate and sequence checks of every
// other message, the plausibility of a report; and what it keeps of them for the operator
// and the durable state. The policy (online_policy.hpp, lockstep_policy.hpp) sees only
// messages that passed.

#include <memory>

#include "packetgrid/net/detail/hub_registry.hpp"

namespace packetgrid::net::detail {

/// A hub's way of deciding, as the intake calls it.
class DevicePolicy {
  public:
    virtual ~DevicePolicy() = default;
    /// Whether the hub serves the device of a hello that passed its credential check (a shard
    /// serves those enrolled in it only); the refusal joins `out` otherwise.
    virtual bool admits(Registry& reg, ConnectionId c, const Hello& h, Replies& out) = 0;
    virtual void request(
        Registry& reg, Device& d, std::uint64_t seq, PacketMode mode, double t_s, Replies& out) = 0;
    /// A plausible report: the policy stores it and settles the device's packet.
    virtual void status(Registry& reg, Device& d, const Status& s, double t_s, Replies& out) = 0;
    /// `d` went offline (its report still in place).
    virtual void device_offline(const Device& d) = 0;
    /// After the devices of a closed connection went offline.
    virtual void connections_closed(Registry& reg, double t_s, Replies& out) = 0;
    virtual double reference_mw() const = 0;
    virtual double target_mw() const = 0;
};

class DeviceIntake {
  public:
    DeviceIntake(Registry& reg, DevicePolicy& policy) : reg_(reg), policy_(policy) {}

    void handle(ConnectionId c, const DeviceMessage& m, double t_s, Replies& out);
    void connection_closed(ConnectionId c, double t_s, Replies& out);
    void set_credentials(std::shared_ptr<const Credentials> credentials);
    DurableHub take_changes(bool with_sequences);
    /// The registry part of a restore (the reference is the policy's).
    void restore(const DurableHub& saved, double t_s);
    /// The operator's view from the devices' reports.
    HubState state(double t_s) const;

  private:
    bool check_sequence(ConnectionId c, Device& d, std::uint64_t seq, Replies& out);
    bool check_credential(ConnectionId c, const Hello& h, Replies& out);
    bool check_registration(ConnectionId c, const Device& d, const Hello& h, Replies& out);
    void hello(ConnectionId c, const Hello& h, Replies& out);
    void status(ConnectionId c, Device& d, const Status& s, double t_s, Replies& out);
    Device* known_device(
        ConnectionId c, std::uint32_t id, std::uint64_t seq, double t_s, Replies& out);

    Registry& reg_;
    DevicePolicy& policy_;
};

}  // namespace packetgrid::net::detail
