// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/connector.hpp"

#include <memory>

namespace packetgrid::net::detail {

std::string ConnectOutcome::message() const {
    const std::string reason = ec == beast::error::timeout ? "timed out" : ec.message();
    return std::string(stage) + ": " + reason;
}

void async_connect(beast::tcp_stream& stream,
                   const Endpoint& server,
                   double timeout_s,
                   ConnectHandler done) {
    // The resolver lives as long as its lookup; a numeric host resolves without a query.
    auto resolver = std::make_shared<tcp::resolver>(stream.get_executor());
    resolver->async_resolve(
        server.host, std::to_string(server.port),
        [&stream, resolver, timeout_s, done = std::move(done)](
            beast::error_code ec, tcp::resolver::results_type addresses) mutable {
            if (ec) return done({ec, "cannot resolve"});
            stream.expires_after(seconds(timeout_s));
            stream.async_connect(addresses, [&stream, done = std::move(done)](
                                                beast::error_code e, const tcp::endpoint&) {
                stream.expires_never();
                if (e) return done({e, "cannot connect"});
                beast::error_code ignored;
                stream.socket().set_option(tcp::no_delay(true), ignored);
                done({});
            });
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
