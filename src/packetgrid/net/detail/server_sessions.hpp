// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the listener's connections, over plain TCP or TLS (the `Stream`
// parameter: beast::tcp_stream or beast::ssl_stream<beast::tcp_stream>). An HTTP session
// serves requests through the router or upgrades to a WebSocket session, which carries the
// frames of one channel's peer. Included by listener.cpp only.

#include <fmt/format.h>

#include <deque>
#include <memory>
#include <sstream>
#include <string>

#include "packetgrid/net/detail/connector.hpp"
#include "packetgrid/net/detail/listener.hpp"
#include "packetgrid/net/detail/web_assets.hpp"

namespace packetgrid::net::detail {

// Runs `f`; an exception is counted and ends the session through `on_error`.
template <typename F, typename G>
void guarded(Listener& listener, F&& f, G&& on_error) {
    try {
        f();
    } catch (const std::exception&) {
        ++listener.counters().handler_exceptions;
        on_error();
    }
}

/// A connection's place among max_connections, held by its session for its whole life.
struct ConnectionSlot {
    ListenerCounters* counters = nullptr;
    explicit ConnectionSlot(ListenerCounters* c) : counters(c) { ++counters->connections_open; }
    ConnectionSlot(ConnectionSlot&& o) noexcept : counters(o.counters) { o.counters = nullptr; }
    ConnectionSlot(const ConnectionSlot&) = delete;
    ~ConnectionSlot() {
        if (counters) --counters->connections_open;
    }
};

template <class Stream>
class WsSession final : public Session, public std::enable_shared_from_this<WsSession<Stream>> {
  public:
    WsSession(Listener& listener,
              Stream&& stream,
              ConnectionSlot slot,
              SessionId id,
              std::unique_ptr<Peer> peer)
        : listener_(listener),
          ws_(std::move(stream)),
          slot_(std::move(slot)),
          id_(id),
          peer_(std::move(peer)),
          deadline_(ws_.get_executor()) {}
    // `leftover`: bytes the client sent after its upgrade request, already read with it.
    void run(http::request<http::string_body> req,
             std::string leftover,
             const std::string& subprotocol) {
        websocket::stream_base::timeout t{};
        t.handshake_timeout = seconds(listener_.options().io_timeout_s);
        t.idle_timeout = seconds(listener_.options().io_timeout_s);
        // A listener is pinged at half the timeout, so a live one (whose pongs count as
        // data) stays while a dead one still closes at the idle timeout.
        t.keep_alive_pings = peer_->listens_only();
        ws_.set_option(t);
        if (!subprotocol.empty())
            ws_.set_option(
                websocket::stream_base::decorator([subprotocol](websocket::response_type& res) {
                    res.set(http::field::sec_websocket_protocol, subprotocol);
                }));
        ws_.read_message_max(peer_->max_message_bytes());
        auto on_accept = [self = this->shared_from_this()](beast::error_code ec) {
            if (ec) return self->closed(ec);
            guarded(
                self->listener_, [&] { self->peer_->opened(self); }, [&] { self->close(); });
            self->read();
        };
        if (leftover.empty()) return ws_.async_accept(req, on_accept);
        // Handed to the stream behind the request it came with, so none of it is lost.
        std::ostringstream raw;
        raw << req;
        handshake_ = raw.str() + leftover;
        ws_.async_accept(asio::buffer(handshake_), on_accept);
    }
    SessionId id() const override { return id_; }
    void close() override {
        beast::error_code ec;
        beast::get_lowest_layer(ws_).socket().close(ec);
    }
    void send_now(std::string frame, bool then_close) override {
        if (closed_ || closing_) return;
        std::size_t& total = listener_.queued_bytes_total();
        if (total + frame.size() > listener_.options().max_queued_bytes_total) {
            ++listener_.counters().slow_consumer_closes;
            return close();
        }
        close_when_drained_ |= then_close;
        queued_bytes_ += frame.size();
        total += frame.size();
        queue_.push_back(std::move(frame));
        if (!writing_) write();
    }
    std::size_t queued_bytes() const override { return queued_bytes_; }
    /// A close frame with `code` and `reason`, after the frame being written (a close is a
    /// write, and Beast allows one at a time: a close started beside a write never reaches
    /// the peer, which then sees the connection drop); frames not yet written are dropped.
    /// The stream reads on until the peer's close frame answers, or its idle timeout.
    void close_politely(websocket::close_code code, const char* reason) {
        if (closing_ || closed_) return;
        if (code == websocket::close_code::too_big) ++listener_.counters().oversize_closes;
        closing_ = true;
        close_reason_ = websocket::close_reason(code, reason);
        while (queue_.size() > (writing_ ? 1u : 0u)) {
            queued_bytes_ -= queue_.back().size();
            listener_.queued_bytes_total() -= queue_.back().size();
            queue_.pop_back();
        }
        if (!writing_) send_close();
    }
    void close_too_big(const char* reason) override {
        close_politely(websocket::close_code::too_big, reason);
    }
    ~WsSession() override { listener_.queued_bytes_total() -= queued_bytes_; }

  private:
    void read() {
        reading_ = true;
        arm_deadline();
        ws_.async_read(buffer_,
                       [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                           self->reading_ = false;
                           self->deadline_.cancel();
                           if (ec) return self->closed(ec);
                           guarded(
                               self->listener_, [&] { self->on_frame(); }, [&] { self->close(); });
                       });
    }
    void on_frame() {
        const std::string text = beast::buffers_to_string(buffer_.data());
        buffer_.consume(buffer_.size());
        ++listener_.counters().frames;
        auto self = this->shared_from_this();
        peer_->frame(*this, text);
        listener_.router().after_input();
        if (queued_bytes_ <= listener_.options().max_queued_bytes && !closed_ && !closing_) read();
    }
    // Beast's idle timeout restarts at every byte, so a byte every few seconds once held an
    // unfinished frame (an unauthenticated hello) open for ever: the whole message must
    // arrive within the I/O timeout of the read that waits for it.
    void arm_deadline() {
        if (peer_->listens_only()) return;
        deadline_.expires_after(seconds(listener_.options().io_timeout_s));
        // The read's own deadline: one that fired as its read completed is not the next's.
        deadline_.async_wait(
            [weak = this->weak_from_this(), read = ++reads_](beast::error_code ec) {
                const auto self = weak.lock();
                if (ec || !self || self->closed_ || !self->reading_ || self->reads_ != read) return;
                ++self->listener_.counters().timeouts;
                self->close();
            });
    }
    void write() {
        writing_ = true;
        ws_.text(true);
        ws_.async_write(asio::buffer(queue_.front()),
                        [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                            self->writing_ = false;
                            if (ec) return self->closed(ec);
                            self->queued_bytes_ -= self->queue_.front().size();
                            self->listener_.queued_bytes_total() -= self->queue_.front().size();
                            self->queue_.pop_front();
                            if (self->closing_) return self->send_close();
                            if (!self->queue_.empty()) return self->write();
                            if (self->close_when_drained_) return self->close();
                            if (!self->reading_ && !self->closed_) self->read();
                        });
    }
    void send_close() {
        writing_ = true;
        ws_.async_close(close_reason_, [self = this->shared_from_this()](beast::error_code ec) {
            self->writing_ = false;
            if (ec) return self->closed(ec);
            self->read();
        });
    }
    void closed(beast::error_code ec) {
        if (closed_) return;
        closed_ = true;
        deadline_.cancel();
        if (ec == websocket::error::message_too_big) ++listener_.counters().oversize_closes;
        if (ec == beast::error::timeout) ++listener_.counters().timeouts;
        listener_.forget(id_);
        guarded(
            listener_,
            [&] {
                peer_->closed(id_);
                listener_.router().after_input();
            },
            [] {});
    }

    Listener& listener_;
    websocket::stream<Stream> ws_;
    ConnectionSlot slot_;
    SessionId id_;
    std::unique_ptr<Peer> peer_;
    asio::steady_timer deadline_;  // the message being read must be complete by then
    std::uint64_t reads_ = 0;      // reads started, to tell a stale deadline
    std::string handshake_;
    beast::flat_buffer buffer_;
    std::deque<std::string> queue_;
    std::size_t queued_bytes_ = 0;
    bool writing_ = false, reading_ = false, closed_ = false, close_when_drained_ = false;
    bool closing_ = false;  // close_politely: a close frame sent or waiting for the write
    websocket::close_reason close_reason_;
};

// A plain HTTP connection: the routes of the channels, or the upgrade to a WebSocket.
template <class Stream>
class HttpSession final : public std::enable_shared_from_this<HttpSession<Stream>> {
  public:
    HttpSession(Listener& listener, Stream&& stream, ConnectionSlot slot)
        : listener_(listener), stream_(std::move(stream)), slot_(std::move(slot)) {}
    void run() {
        parser_.emplace();
        parser_->body_limit(listener_.options().max_body_bytes);
        parser_->header_limit(16 * 1024);
        beast::get_lowest_layer(stream_).expires_after(seconds(listener_.options().io_timeout_s));
        http::async_read(stream_, buffer_, *parser_,
                         [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                             guarded(
                                 self->listener_, [&] { self->on_request(ec); },
                                 [&] { self->finish(); });
                         });
    }

  private:
    static HttpRequestView view(const http::request<http::string_body>& req) {
        const auto field = [&](http::field f) {
            const auto v = req[f];
            return std::string_view(v.data(), v.size());
        };
        return {std::string_view(req.method_string().data(), req.method_string().size()),
                std::string_view(req.target().data(), req.target().size()),
                field(http::field::authorization),
                req.body(),
                field(http::field::cookie),
                field(http::field::origin),
                field(http::field::host),
                field(http::field::sec_websocket_protocol)};
    }
    void on_request(beast::error_code ec) {
        if (ec) {
            if (ec == beast::error::timeout) ++listener_.counters().timeouts;
            if (ec != http::error::end_of_stream) ++listener_.counters().http_errors;
            return finish();
        }
        auto req = parser_->release();
        if (websocket::is_upgrade(req)) return upgrade(std::move(req));
        ++listener_.counters().http_requests;
        const HttpReply reply = listener_.router().http(view(req));
        if (reply.status != 200) ++listener_.counters().http_errors;
        respond(reply, req.version(), req.keep_alive());
    }
    void respond(const HttpReply& reply, unsigned version, bool keep_alive) {
        auto res = std::make_shared<http::response<http::string_body>>(
            static_cast<http::status>(reply.status), version);
        const auto sv = [](std::string_view v) { return beast::string_view(v.data(), v.size()); };
        res->set(http::field::content_type, sv(reply.content_type));
        if (!reply.set_cookie.empty()) res->set(http::field::set_cookie, reply.set_cookie);
        // Every reply: the dashboard loads nothing from elsewhere, runs no inline script and
        // is never framed; no type is guessed, nothing is cached.
        res->set("Content-Security-Policy", sv(kContentSecurityPolicy));
        res->set("X-Content-Type-Options", "nosniff");
        res->set(http::field::cache_control, "no-store");
        res->set("Referrer-Policy", "no-referrer");
        res->keep_alive(keep_alive);
        res->body() = reply.body;
        res->prepare_payload();
        http::async_write(
            stream_, *res,
            [self = this->shared_from_this(), res](beast::error_code wec, std::size_t) {
                if (wec || !res->keep_alive()) return self->finish();
                self->run();
            });
    }
    void upgrade(http::request<http::string_body> req) {
        Upgrade u = listener_.router().upgrade(view(req));
        if (!u.peer) {
            ++listener_.counters().http_errors;
            return respond(u.refusal.value_or(HttpReply{404, "{\"error\":\"no such route\"}\n"}),
                           req.version(), false);
        }
        beast::get_lowest_layer(stream_).expires_never();
        const SessionId id = listener_.router().next_session_id();
        std::string leftover = beast::buffers_to_string(buffer_.data());
        auto ws = std::make_shared<WsSession<Stream>>(listener_, std::move(stream_),
                                                      std::move(slot_), id, std::move(u.peer));
        listener_.track(id, ws);
        ws->run(std::move(req), std::move(leftover), u.subprotocol);
    }
    void finish() {
        beast::error_code ec;
        beast::get_lowest_layer(stream_).socket().shutdown(tcp::socket::shutdown_both, ec);
        beast::get_lowest_layer(stream_).close();
    }

    Listener& listener_;
    Stream stream_;
    ConnectionSlot slot_;
    beast::flat_buffer buffer_;
    std::optional<http::request_parser<http::string_body>> parser_;
};

}  // namespace packetgrid::net::detail
