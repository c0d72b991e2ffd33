// SPDX-License-Identifier: MIT
#pragma once

// A connection to a NATS server or cluster (Debian's libnats), the coordination plane of the
// sharded VPP (docs/scale-out.md). libnats delivers subscribed messages on its own thread;
// they queue here and the owner takes them with wait(), so the owner's loop stays the only
// thread that touches its state.

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/fields.hpp"

namespace packetgrid::net {

/// The broker cannot be reached or refused an operation; the message names the URL.
class BrokerError : public core::Error {
  public:
    explicit BrokerError(const std::string& what) : core::Error(what) {}
};

/// Whether a URL list is all tls://, or all nats:// on loopback (127.0.0.0/8, ::1,
/// localhost). With tls:// the certificate must name the first URL's host, so a list over
/// TLS is of one host name (a cluster's certificate carrying it).
bool is_safe_broker_url(const std::string& urls);

struct NatsOptions {
    /// One server ("nats://127.0.0.1:4222") or a cluster's servers separated by commas; the
    /// client fails over between them.
    std::string url = "nats://127.0.0.1:4222";
    /// Shown in the server's connection list ("packetgrid shard 1/4").
    std::string name = "packetgrid";
    /// How long the first connection may take before the constructor gives up, s.
    double connect_timeout_s = 2.0;
    /// After a lost connection: attempts per server (-1: forever) and the pause between
    /// rounds, s. The defaults ride out a restarted node for about 30 s.
    int max_reconnects = 120;
    double reconnect_wait_s = 0.25;
    /// The identity the broker knows this process by, and its password (empty: none). The
    /// broker's permissions for that user are what make a subject name its sender
    /// (broker_subjects.hpp); the password never goes on a command line
    /// (PACKETGRID_NATS_USER, PACKETGRID_NATS_PASSWORD).
    std::string user, password;
    /// With tls:// URLs: the CA certificate (PEM) the broker's certificate must chain to; its
    /// name is checked against the URL's host. Empty: the system's CAs.
    std::string tls_ca_file;

    template <class V>
    void visit(V& v) {
        v("url", url, {"", "NATS server URL(s), comma-separated"});
        v("user", user, {"", "the broker user"});
        v("tls_ca_file", tls_ca_file, {"", "CA of the broker's certificate (tls://)"});
        v("connect_timeout_s", connect_timeout_s, {"s", "first connection timeout"});
        v("max_reconnects", max_reconnects, {"", "reconnect attempts per server (-1: forever)"});
        v("reconnect_wait_s", reconnect_wait_s, {"s", "pause between reconnect rounds"});
        v.rule("url", url, url.rfind("nats://", 0) == 0 || url.rfind("tls://", 0) == 0,
               "starts with nats:// or tls://");
        v.rule("url", url, is_safe_broker_url(url),
               "is all tls://, or all nats:// on loopback (a password would cross the network in "
               "the clear)");
        v.rule("user", user, !user.empty() || password.empty(), "is given with a password");
        PG_RULE(v, connect_timeout_s, connect_timeout_s > 0.0 && connect_timeout_s <= 600.0);
        PG_RULE(v, max_reconnects, max_reconnects >= -1);
        PG_RULE(v, reconnect_wait_s, reconnect_wait_s >= 0.0 && reconnect_wait_s <= 60.0);
    }
    bool is_valid(core::Refusal* why = nullptr) const { return core::check_rules(*this, why); }
};

/// A message taken from a subscription.
struct BrokerMessage {
    std::string subject;
    std::string payload;
};

/// Counters of one connection (libnats's statistics plus the queue's).
struct BrokerCounters {
    std::uint64_t messages_in = 0, messages_out = 0, bytes_in = 0, bytes_out = 0;
    std::uint64_t reconnects = 0;
};

class NatsConnection {
  public:
    /// Connects (throws core::ConfigError for bad options, BrokerError naming the URL when
    /// no server answers within the timeout).
    explicit NatsConnection(const NatsOptions& options);
    ~NatsConnection();
    NatsConnection(const NatsConnection&) = delete;
    NatsConnection& operator=(const NatsConnection&) = delete;

    /// Queues a message for the subject; throws BrokerError once the connection is closed
    /// for good (while reconnecting, libnats buffers it).
    void publish(std::string_view subject, std::string_view payload);
    /// Subscribes to a subject (NATS wildcards `*` and `>` allowed); its messages queue for
    /// wait(). Throws BrokerError.
    void subscribe(std::string_view subject);
    /// Takes the oldest queued message, waiting up to timeout_s; false if none came.
    bool wait(BrokerMessage* out, double timeout_s);
    /// Waits until the server has processed everything published so far; throws
    /// BrokerError on timeout.
    void flush(double timeout_s);

    bool connected() const;
    BrokerCounters counters() const;
    const std::string& url() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace packetgrid::net
