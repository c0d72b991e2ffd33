// SPDX-License-Identifier: MIT
#pragma once
// What every hub that holds devices shares (OnlineHub, LockstepHub, ShardHub): the Hub and
// DeviceHub facets over its registry of devices and the intake that checks their messages
// (docs/security.md, "What a device may report"). The hubs differ in their policy, which
// the intake calls once a message has passed.

#include <memory>

#include "packetgrid/net/hub.hpp"

namespace packetgrid::net {

namespace detail {
struct Registry;
class DeviceIntake;
}  // namespace detail

class DeviceHubBase : public Hub, public DeviceHub {
  public:
    DeviceHubBase(const DeviceHubBase&) = delete;
    DeviceHubBase& operator=(const DeviceHubBase&) = delete;

    const HubOptions& options() const final;
    HubState state(double t_s) const final;
    const HubCounters& counters() const final;

    void handle(ConnectionId c, const DeviceMessage& m, double t_s, Replies& out) final;
    void refuse(ConnectionId c, const ProtocolError& e, Replies& out) final;
    void connection_closed(ConnectionId c, double t_s, Replies& out) final;
    void set_credentials(std::shared_ptr<const Credentials> credentials) final;
    bool has_ledger_changes() const final;
    DurableHub take_changes(bool with_sequences) final;
    void restore(const DurableHub& saved, double t_s) override;

  protected:
    /// `reg` and `intake` belong to the derived hub, which outlives this base's use of them.
    DeviceHubBase(detail::Registry& reg, detail::DeviceIntake& intake)
        : reg_(reg), intake_(intake) {}
    ~DeviceHubBase() override = default;

  private:
    detail::Registry& reg_;
    detail::DeviceIntake& intake_;
};

}  // namespace packetgrid::net
