// SPDX-License-Identifier: MIT
#pragma once
// A hub is one VPP as a VPP server runs it, without the network: the server's channels feed
// it parsed messages on one thread and send what it answers; tests feed it directly. There
// are four, one per part a server plays (docs/scale-out.md):
//
//   OnlineHub      every device; a request decided as it arrives (online_hub.hpp)
//   LockstepHub    every device; a step's requests decided on the grid's reference
//   ShardHub       one shard's devices; steps closed to the aggregator over the broker
//   AggregatorHub  no devices; the shards' steps combined, the cutoff decided
//
// Each is a Hub, and has the facets of what it does: DeviceHub (it holds devices), GridVpp
// (the grid side sees it), BrokerPeer (it speaks over the broker), TimedHub (it has
// deadlines of its own). A channel of the server sees only the facet it needs.

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "packetgrid/net/broker_subjects.hpp"
#include "packetgrid/net/credentials.hpp"
#include "packetgrid/net/durable_hub.hpp"
#include "packetgrid/net/hub_figures.hpp"
#include "packetgrid/net/hub_options.hpp"
#include "packetgrid/net/nats_connection.hpp"
#include "packetgrid/net/protocol.hpp"

namespace packetgrid::net {

using ConnectionId = std::uint64_t;

/// Every answer a hub gives: messages addressed to connections. A device message's answers
/// go to its own connection; a lockstep decision to every connection with devices.
using Replies = std::vector<std::pair<ConnectionId, ServerMessage>>;

/// Server-side latencies of a hub, ms, bounded samples (empty where a hub has none).
struct HubLatencies {
    /// From a request's arrival to its decision (lockstep: the wait for the step's reference
    /// included; online a request is decided as it is read).
    std::span<const double> request_to_decision_ms;
    /// Aggregator: from a step's cutoff to the close of the next step (the shards' devices
    /// ran it and every shard reported it).
    std::span<const double> step_completion_ms;
};

/// What every hub is.
class Hub {
  public:
    virtual ~Hub() = default;
    virtual const HubOptions& options() const = 0;
    const std::string& vpp() const { return options().vpp; }
    virtual HubRole role() const = 0;
    /// A shard's place (a whole hub's is 0 of 1; an aggregator's 0 of its shard count).
    virtual ShardPlace place() const = 0;
    /// The operator's view of the VPP at server time `t_s` (/api/state, the dashboard).
    virtual HubState state(double t_s) const = 0;
    virtual const HubCounters& counters() const = 0;
    virtual HubLatencies latencies() const = 0;
};

/// A hub that holds devices (OnlineHub, LockstepHub, ShardHub): their messages and
/// connections, their credentials, and what the durable state keeps of them.
class DeviceHub {
  public:
    virtual ~DeviceHub() = default;
    /// Handles one message from connection `c` at server time `t_s`; its answers join `out`.
    /// Never throws on the message's content.
    virtual void handle(ConnectionId c, const DeviceMessage& m, double t_s, Replies& out) = 0;
    /// Counts an item refused before it reached the hub (a parse error, a server limit) and
    /// answers it on `c`.
    virtual void refuse(ConnectionId c, const ProtocolError& e, Replies& out) = 0;
    /// A connection closed: its devices go offline; the packets they were running are lost.
    virtual void connection_closed(ConnectionId c, double t_s, Replies& out) = 0;
    /// The credentials devices are checked against from now on (the file changed). A revoked
    /// device is refused at its next message, with a `revoked` error that closes its
    /// connection.
    virtual void set_credentials(std::shared_ptr<const Credentials> credentials) = 0;

    /// Whether a registration or a packet changed since the last take_changes: the server
    /// must then commit before it sends the replies that follow.
    virtual bool has_ledger_changes() const = 0;
    /// The devices whose registration or packet changed since the last call (and, with
    /// `with_sequences`, those whose sequence mark alone advanced), with the reference and
    /// the counters: what the state store writes in one transaction.
    virtual DurableHub take_changes(bool with_sequences) = 0;
    /// Starts from a saved state at server time `t_s`: packets whose end has passed
    /// complete, the others keep running (counted in recovered_packets); the devices are
    /// offline until they say hello again.
    virtual void restore(const DurableHub& saved, double t_s) = 0;
};

/// A hub the grid side talks to over /ws/grid (OnlineHub, LockstepHub, AggregatorHub).
class GridVpp {
  public:
    virtual ~GridVpp() = default;
    /// Whether each step's decisions wait for the grid's reference of that step.
    virtual bool lockstep() const = 0;
    /// The grid's reference. Online: followed from the server's next period on (`step` is
    /// not used). Lockstep: for the period that starts after the state of `step`, decided
    /// now, or once that step's state is complete; false, and nothing done, for a step out
    /// of turn.
    virtual bool reference(std::int64_t step, double p_ref_mw, double t_s, Replies& out) = 0;
    /// States ready for the grid side since the last call, oldest first.
    virtual std::vector<PublishedState> take_published() = 0;
};

/// A hub that speaks over the broker (ShardHub, AggregatorHub; docs/scale-out.md).
class BrokerPeer {
  public:
    virtual ~BrokerPeer() = default;
    /// The subjects it takes, subscribed before the server says it is up.
    virtual std::vector<std::string> subscriptions() const = 0;
    /// A message the broker delivered for this hub's VPP (`subject` read from it). A shard's
    /// answers to its devices join `out`. False, with `why`, for a message that does not
    /// parse or does not belong (counted; never a crash).
    virtual bool broker_message(const BrokerSubject& subject,
                                const BrokerMessage& m,
                                double t_s,
                                Replies& out,
                                std::string* why) = 0;
    /// Its messages for the broker since the last call, in order.
    virtual std::vector<BrokerMessage> take_broker_messages() = 0;
};

/// A hub with deadlines of its own: steps that close without every report, messages sent
/// again until answered (LockstepHub, ShardHub, AggregatorHub).
class TimedHub {
  public:
    virtual ~TimedHub() = default;
    /// Closes what is past its deadline at server time `t_s`; answers join `out`.
    virtual void tick(double t_s, Replies& out) = 0;
};

}  // namespace packetgrid::net
