// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the VPP server is a listener that routes each connection to a
// channel, one per kind of peer (docs/architecture.md, "The server's channels"): devices
// (/ws/device, and MQTT links through the broker), the grid side (/ws/grid), the operator's
// HTTP API and the dashboard's files, the dashboard's live stream (/ws/ui), and the broker of
// a sharded VPP. A channel owns its sessions, timers and counters; a new protocol is a new
// channel. Everything here runs on the server's one network thread.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

namespace packetgrid::net::detail {

using SessionId = std::uint64_t;

/// An HTTP request as a channel sees it, a WebSocket upgrade's included (views into the
/// request, valid during the call).
struct HttpRequestView {
    std::string_view method;         ///< "GET", "POST", ...
    std::string_view target;         ///< the request target, as sent
    std::string_view authorization;  ///< the Authorization header ("Bearer <token>")
    std::string_view body;
    std::string_view cookie{};        ///< the Cookie header (the dashboard's session)
    std::string_view origin{};        ///< the Origin header (browsers send it with every POST)
    std::string_view host{};          ///< the Host header
    std::string_view subprotocols{};  ///< Sec-WebSocket-Protocol, as offered (OCPP names one)
};

/// An HTTP answer: JSON, or one of the dashboard's files.
struct HttpReply {
    int status = 200;
    std::string body;
    std::string_view content_type = "application/json";
    std::string set_cookie{};  ///< a Set-Cookie header to send, if not empty
};

/// One connection as a channel sees it: where its frames go.
class Session {
  public:
    virtual ~Session() = default;
    virtual SessionId id() const = 0;
    /// Queues a frame for writing now; `then_close` closes once the queue has drained.
    virtual void send_now(std::string frame, bool then_close) = 0;
    virtual void close() = 0;
    /// Closes with WebSocket status 1009 (a message over the channel's limit), politely:
    /// after the frame being written, with `reason`, counted as an oversize close.
    virtual void close_too_big(const char* reason) = 0;
    /// Bytes queued and not yet written (0 where the transport queues for itself).
    virtual std::size_t queued_bytes() const = 0;
};

/// What a channel keeps of one of its sessions and how it answers the session's frames: made
/// by the channel when it takes the session, owned by the session, so a session's state is
/// its own (a device link's VPP and whether it said hello; a stream's signed-in principal).
class Peer {
  public:
    virtual ~Peer() = default;
    /// The largest message the session reads (a larger one closes it with status 1009).
    virtual std::size_t max_message_bytes() const = 0;
    /// Whether the peer may only listen (the dashboard's stream): kept open by pings while
    /// it answers them. Any other peer must complete each message (its hello first) within
    /// the server's I/O timeout of starting to wait for it, however its bytes trickle in.
    virtual bool listens_only() const { return false; }
    /// The session is open: `self` is how the channel reaches it from now on.
    virtual void opened(const std::shared_ptr<Session>& self) = 0;
    /// A text frame from the peer.
    virtual void frame(Session& self, std::string_view text) = 0;
    /// The session closed, for any reason; the channel forgets it.
    virtual void closed(SessionId id) = 0;
};

/// A channel's answer to a WebSocket upgrade: taken (with its peer, and the subprotocol
/// chosen among those offered, if any), refused with an HTTP reply, or not for this channel.
struct Upgrade {
    std::unique_ptr<Peer> peer;
    std::string subprotocol;
    std::optional<HttpReply> refusal;
    static Upgrade not_mine() { return {}; }
    bool mine() const { return peer != nullptr || refusal.has_value(); }
};

/// One kind of peer of the server. A channel that serves no route (the broker's; an OpenADR
/// client) only opens, drains and closes.
class Channel {
  public:
    virtual ~Channel() = default;
    /// Starts its timers and outbound connections; the server listens already.
    virtual void open() {}
    /// Stops them and closes its sessions (the server is stopping).
    virtual void close() {}
    /// An HTTP request: the reply if the route is this channel's, nullopt otherwise.
    virtual std::optional<HttpReply> http(const HttpRequestView&) { return std::nullopt; }
    /// A WebSocket upgrade request.
    virtual Upgrade upgrade(const HttpRequestView&) { return Upgrade::not_mine(); }
    /// After each input the server handled (a frame, a broker message, a timer): sends what
    /// the hubs have for this channel's peers since the last time.
    virtual void drain() {}
};

}  // namespace packetgrid::net::detail
