// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: how every client of ours reaches a server (WsClient and
// http_request, the grid link, the bridge, the load generator): the host's name resolved,
// its addresses tried in turn, and over TLS the handshake with SNI and the server's
// certificate checked against the CA and the host name (docs/security.md, "Encryption").

#include <chrono>
#include <functional>
#include <string>

#include "packetgrid/net/detail/tls.hpp"
#include "packetgrid/net/endpoint.hpp"

namespace packetgrid::net::detail {

using TlsTcpStream = beast::ssl_stream<beast::tcp_stream>;

/// What a connection attempt ended with: nothing (connected), or the stage that failed and
/// why ("cannot connect", "connection refused").
struct ConnectOutcome {
    beast::error_code ec;
    const char* stage = "";  ///< "cannot resolve", "cannot connect", "TLS handshake failed"
    explicit operator bool() const { return !ec; }
    /// "<stage>: <reason>" ("timed out" for a stage that ran out of time).
    std::string message() const;
};
using ConnectHandler = std::function<void(const ConnectOutcome&)>;

/// Opens `stream` to `server` (whose `tls` must be false): resolves its host, connects to
/// the first address that answers and turns Nagle off; each stage bounded by `timeout_s`
/// (a lookup still running then is abandoned, its answer dropped: its thread ends within the
/// system resolver's own timeouts, and the stream's io_context waits for it on destruction).
/// `done` runs on the stream's executor. The stream's own timeout is off afterwards.
void async_connect(beast::tcp_stream& stream,
                   const Endpoint& server,
                   double timeout_s,
                   ConnectHandler done);
/// The same, then the TLS handshake as a client of `server.host` (SNI for a name; the
/// certificate must name the host, as a DNS name or an IP address, and chain to the
/// stream's context's CA).
void async_connect(TlsTcpStream& stream,
                   const Endpoint& server,
                   double timeout_s,
                   ConnectHandler done);

/// `s` seconds as the steady clock's duration.
inline std::chrono::steady_clock::duration seconds(double s) {
    return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(s));
}

}  // namespace packetgrid::net::detail
