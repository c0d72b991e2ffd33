// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/connector.hpp"

#include <memory>
#include <utility>

namespace packetgrid::net::detail {

std::string ConnectOutcome::message() const {
    const std::string reason = ec == beast::error::timeout ? "timed out" : ec.message();
    return std::string(stage) + ": " + reason;
}

namespace {

// A name lookup in flight. getaddrinfo cannot be interrupted (it runs on the resolver's own
// thread), so the lookup's deadline is a timer: if it fires first the attempt ends "timed
// out" and the late answer is dropped. The lookup's thread still finishes on its own, within
// the system resolver's timeouts (resolv.conf(5)); a numeric host needs no query at all.
struct Lookup {
    template <class Executor>
    explicit Lookup(const Executor& ex) : resolver(ex), deadline(ex) {}
    tcp::resolver resolver;
    asio::steady_timer deadline;
    ConnectHandler done;  // empty once the attempt has ended one way or the other
};

void connect_to(beast::tcp_stream& stream,
                const tcp::resolver::results_type& addresses,
                double timeout_s,
                ConnectHandler done) {
    stream.expires_after(seconds(timeout_s));
    stream.async_connect(
        addresses, [&stream, done = std::move(done)](beast::error_code e, const tcp::endpoint&) {
            stream.expires_never();
            if (e) return done({e, "cannot connect"});
            beast::error_code ignored;
            stream.socket().set_option(tcp::no_delay(true), ignored);
            done({});
        });
}

}  // namespace

void async_connect(beast::tcp_stream& stream,
                   const Endpoint& server,
                   double timeout_s,
                   ConnectHandler done) {
    auto lookup = std::make_shared<Lookup>(stream.get_executor());
    lookup->done = std::move(done);
    lookup->deadline.expires_after(seconds(timeout_s));
    lookup->deadline.async_wait([lookup](beast::error_code ec) {
        if (ec || !lookup->done) return;
        lookup->resolver.cancel();
        std::exchange(lookup->done, {})({beast::error::timeout, "cannot resolve"});
    });
    lookup->resolver.async_resolve(
        server.host, std::to_string(server.port),
        [&stream, lookup, timeout_s](beast::error_code ec, tcp::resolver::results_type addresses) {
            if (!lookup->done) return;  // the deadline came first
            lookup->deadline.cancel();
            ConnectHandler finish = std::exchange(lookup->done, {});
            if (ec) return finish({ec, "cannot resolve"});
            connect_to(stream, addresses, timeout_s, std::move(finish));
        });
}

void async_connect(TlsTcpStream& stream,
                   const Endpoint& server,
                   double timeout_s,
                   ConnectHandler done) {
    if (!set_server_name(stream.native_handle(), server.host)) {
        // Asynchronous like every other outcome: the caller's handler never runs inside
        // this call.
        return asio::post(stream.get_executor(), [done = std::move(done)] {
            done({asio::error::invalid_argument, "cannot set the server name"});
        });
    }
    async_connect(stream.next_layer(), server, timeout_s,
                  [&stream, timeout_s, done = std::move(done)](const ConnectOutcome& c) mutable {
                      if (!c) return done(c);
                      stream.next_layer().expires_after(seconds(timeout_s));
                      stream.async_handshake(
                          ssl::stream_base::client,
                          [&stream, done = std::move(done)](beast::error_code e) {
                              stream.next_layer().expires_never();
                              done({e, e ? "TLS handshake failed" : ""});
                          });
                  });
}

}  // namespace packetgrid::net::detail
