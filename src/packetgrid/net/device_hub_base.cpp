// SPDX-License-Identifier: MIT
#include "packetgrid/net/device_hub_base.hpp"

#include "packetgrid/net/detail/device_intake.hpp"

namespace packetgrid::net {

const HubOptions& DeviceHubBase::options() const {
    return reg_.options;
}

HubState DeviceHubBase::state(double t_s) const {
    return intake_.state(t_s);
}

const HubCounters& DeviceHubBase::counters() const {
    return reg_.counters;
}

void DeviceHubBase::handle(ConnectionId c, const DeviceMessage& m, double t_s, Replies& out) {
    intake_.handle(c, m, t_s, out);
}

void DeviceHubBase::refuse(ConnectionId c, const ProtocolError& e, Replies& out) {
    reg_.refuse(c, e, out);
}

void DeviceHubBase::connection_closed(ConnectionId c, double t_s, Replies& out) {
    intake_.connection_closed(c, t_s, out);
}

void DeviceHubBase::set_credentials(std::shared_ptr<const Credentials> credentials) {
    intake_.set_credentials(std::move(credentials));
}

bool DeviceHubBase::has_ledger_changes() const {
    return !reg_.dirty.empty();
}

DurableHub DeviceHubBase::take_changes(bool with_sequences) {
    return intake_.take_changes(with_sequences);
}

void DeviceHubBase::restore(const DurableHub& saved, double t_s) {
    intake_.restore(saved, t_s);
}

}  // namespace packetgrid::net
