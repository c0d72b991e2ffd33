// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the VPP server's connections, over plain TCP or TLS (the
// `Stream` parameter: beast::tcp_stream or beast::ssl_stream<beast::tcp_stream>). An HTTP
// session serves the operator API or upgrades to a WebSocket session (device or grid). No
// exception leaves a handler: each is caught at the session's boundary, counted, and the
// connection closed.

#include <fmt/format.h>

#include <deque>
#include <memory>
#include <sstream>
#include <string>

#include "packetgrid/net/detail/server_core.hpp"
#include "packetgrid/net/detail/web_assets.hpp"

namespace packetgrid::net::detail {

inline std::chrono::steady_clock::duration seconds(double s) {
    return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(s));
}

// Runs `f`; an exception is counted and ends the session through `on_error`.
template <typename F, typename G>
void guarded(ServerCore& core, F&& f, G&& on_error) {
    try {
        f();
    } catch (const std::exception&) {
        ++core.counters.handler_exceptions;
        on_error();
    }
}

template <class Stream>
class WsSession final : public Session, public std::enable_shared_from_this<WsSession<Stream>> {
  public:
    WsSession(ServerCore& core,
              Stream&& stream,
              ConnectionSlot slot,
              ConnectionId id,
              Channel channel,
              UiPrincipal ui = {})
        : core_(core),
          ws_(std::move(stream)),
          slot_(std::move(slot)),
          id_(id),
          channel_(channel),
          ui_(std::move(ui)) {
        tokens_ = core.options.max_messages_per_s;
        last_refill_ = std::chrono::steady_clock::now();
    }
    // `leftover`: bytes the client sent after its upgrade request, already read with it.
    void run(http::request<http::string_body> req, std::string leftover) {
        websocket::stream_base::timeout t{};
        t.handshake_timeout = seconds(core_.options.io_timeout_s);
        t.idle_timeout = seconds(core_.options.io_timeout_s);
        t.keep_alive_pings = false;
        ws_.set_option(t);
        // A dashboard stream takes up to 16 times its limit and closes itself, politely, on
        // a message over it (ui_too_big); beyond that Beast drops the connection.
        ws_.read_message_max(channel_ == Channel::kUi ? 16 * kMaxUiMessageBytes
                                                      : core_.options.max_message_bytes);
        auto on_accept = [self = this->shared_from_this()](beast::error_code ec) {
            if (ec) return self->closed(ec);
            if (self->channel_ == Channel::kUi) self->open_ui_stream();
            self->read();
        };
        if (leftover.empty()) return ws_.async_accept(req, on_accept);
        // Handed to the stream behind the request it came with, so none of it is lost.
        std::ostringstream raw;
        raw << req;
        handshake_ = raw.str() + leftover;
        ws_.async_accept(asio::buffer(handshake_), on_accept);
    }
    void close() override {
        beast::error_code ec;
        beast::get_lowest_layer(ws_).socket().close(ec);
    }
    void send_now(std::string frame, bool then_close) override {
        if (closed_ || closing_) return;
        if (core_.queued_bytes_total + frame.size() > core_.options.max_queued_bytes_total) {
            ++core_.counters.slow_consumer_closes;
            return close();
        }
        close_when_drained_ |= then_close;
        queued_bytes_ += frame.size();
        core_.queued_bytes_total += frame.size();
        queue_.push_back(std::move(frame));
        if (!writing_) write();
    }
    std::size_t queued_bytes() const override { return queued_bytes_; }
    ~WsSession() override { core_.queued_bytes_total -= queued_bytes_; }

  private:
    void open_ui_stream() {
        const std::optional<Role> role = core_.ui_role(ui_);
        core_.ui_sessions[id_] = this->weak_from_this();
        send_now(core_.ui_feed.hello_frame(role ? to_string(*role) : "none"), !role);
    }
    void read() {
        reading_ = true;
        ws_.async_read(buffer_,
                       [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                           self->reading_ = false;
                           if (ec) return self->closed(ec);
                           guarded(
                               self->core_, [&] { self->on_frame(); }, [&] { self->close(); });
                       });
    }
    // Token bucket: max_messages_per_s with a burst of one second's worth.
    bool admit(std::size_t items) {
        const auto now = std::chrono::steady_clock::now();
        const double rate = core_.options.max_messages_per_s;
        tokens_ = std::min(
            rate, tokens_ + rate * std::chrono::duration<double>(now - last_refill_).count());
        last_refill_ = now;
        if (tokens_ < static_cast<double>(items)) return false;
        tokens_ -= static_cast<double>(items);
        return true;
    }
    void on_frame() {
        const std::string text = beast::buffers_to_string(buffer_.data());
        buffer_.consume(buffer_.size());
        ++core_.counters.frames;
        auto self = this->shared_from_this();
        if (channel_ == Channel::kUi && text.size() > kMaxUiMessageBytes) {
            ++core_.counters.oversize_closes;
            return close_politely(websocket::close_code::too_big,
                                  "a dashboard message is 4096 bytes at most");
        }
        if (channel_ == Channel::kUi) {
            send_now(admit(1) ? core_.on_ui_frame(ui_, text)
                              : R"({"type":"ack","ok":false,"why":"too many messages: slow down"})",
                     false);
        } else if (channel_ == Channel::kGrid) {
            bool welcomed = false, let_go = false;
            std::string reply = core_.on_grid_frame(id_, text, &welcomed, &let_go);
            if (!reply.empty()) send_now(std::move(reply), let_go);
            if (welcomed) {
                core_.grid_sessions[id_] = this->weak_from_this();
                for (const auto& state : core_.latest_state)
                    if (!state.empty()) send_now(state, false);
            }
        } else {
            // The frame's items count against the rate before it is parsed: a flood costs
            // the server no parsing.
            const std::size_t items =
                std::max<std::size_t>(1, std::count(text.begin(), text.end(), '{'));
            DeviceFrameResult r =
                core_.on_device_frame(id_, text, admit(items), &hub_, &authenticated_);
            if (!r.reply.empty() || r.close)
                core_.deliver(self, std::move(r.reply), r.durable, r.close);
        }
        core_.publish();
        if (queued_bytes_ <= core_.options.max_queued_bytes && !closed_) read();
    }
    void write() {
        writing_ = true;
        ws_.text(true);
        ws_.async_write(asio::buffer(queue_.front()),
                        [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                            self->writing_ = false;
                            if (ec) return self->closed(ec);
                            self->queued_bytes_ -= self->queue_.front().size();
                            self->core_.queued_bytes_total -= self->queue_.front().size();
                            self->queue_.pop_front();
                            if (self->closing_) return self->send_close();
                            if (!self->queue_.empty()) return self->write();
                            if (self->close_when_drained_) return self->close();
                            if (!self->reading_ && !self->closed_) self->read();
                        });
    }
    // A close frame with `code` and `reason`, after the frame being written (a close is a
    // write, and Beast allows one at a time: a close started beside a write never reaches the
    // peer, which then sees the connection drop); frames not yet written are dropped. The
    // stream reads on until the peer's close frame answers, or its idle timeout.
    void close_politely(websocket::close_code code, const char* reason) {
        if (closing_ || closed_) return;
        closing_ = true;
        close_reason_ = websocket::close_reason(code, reason);
        while (queue_.size() > (writing_ ? 1u : 0u)) {
            queued_bytes_ -= queue_.back().size();
            core_.queued_bytes_total -= queue_.back().size();
            queue_.pop_back();
        }
        if (!writing_) send_close();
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
        if (ec == websocket::error::message_too_big) ++core_.counters.oversize_closes;
        if (ec == beast::error::timeout) ++core_.counters.timeouts;
        guarded(
            core_, [&] { core_.connection_closed(id_); }, [] {});
    }

    ServerCore& core_;
    websocket::stream<Stream> ws_;
    ConnectionSlot slot_;
    ConnectionId id_;
    Channel channel_;
    UiPrincipal ui_;  // kUi: who opened the stream
    int hub_ = -1;
    bool authenticated_ = false;
    std::string handshake_;
    beast::flat_buffer buffer_;
    std::deque<std::string> queue_;
    std::size_t queued_bytes_ = 0;
    bool writing_ = false, reading_ = false, closed_ = false, close_when_drained_ = false;
    bool closing_ = false;  // close_politely: a close frame sent or waiting for the write
    websocket::close_reason close_reason_;
    double tokens_ = 0.0;
    std::chrono::steady_clock::time_point last_refill_;
};

// A plain HTTP connection: the operator API, or the upgrade to a WebSocket.
template <class Stream>
class HttpSession final : public std::enable_shared_from_this<HttpSession<Stream>> {
  public:
    HttpSession(ServerCore& core, Stream&& stream, ConnectionSlot slot)
        : core_(core), stream_(std::move(stream)), slot_(std::move(slot)) {}
    void run() {
        parser_.emplace();
        parser_->body_limit(core_.options.max_message_bytes);
        parser_->header_limit(16 * 1024);
        beast::get_lowest_layer(stream_).expires_after(seconds(core_.options.io_timeout_s));
        http::async_read(stream_, buffer_, *parser_,
                         [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                             guarded(
                                 self->core_, [&] { self->on_request(ec); },
                                 [&] { self->finish(); });
                         });
    }

  private:
    void on_request(beast::error_code ec) {
        if (ec) {
            if (ec == beast::error::timeout) ++core_.counters.timeouts;
            if (ec != http::error::end_of_stream) ++core_.counters.http_errors;
            return finish();
        }
        auto req = parser_->release();
        if (websocket::is_upgrade(req)) return upgrade(std::move(req));
        ++core_.counters.http_requests;
        const ApiReply reply = handle_api(core_, api_request(req));
        if (reply.status != 200) ++core_.counters.http_errors;
        auto res = std::make_shared<http::response<http::string_body>>(
            static_cast<http::status>(reply.status), req.version());
        const auto view = [](std::string_view v) { return beast::string_view(v.data(), v.size()); };
        res->set(http::field::content_type, view(reply.content_type));
        if (!reply.set_cookie.empty()) res->set(http::field::set_cookie, reply.set_cookie);
        // Every reply: the dashboard loads nothing from elsewhere, runs no inline script
        // and is never framed; no type is guessed, nothing is cached.
        res->set("Content-Security-Policy", view(kContentSecurityPolicy));
        res->set("X-Content-Type-Options", "nosniff");
        res->set(http::field::cache_control, "no-store");
        res->set("Referrer-Policy", "no-referrer");
        res->keep_alive(req.keep_alive());
        res->body() = reply.body;
        res->prepare_payload();
        http::async_write(
            stream_, *res,
            [self = this->shared_from_this(), res](beast::error_code wec, std::size_t) {
                if (wec || !res->keep_alive()) return self->finish();
                self->run();
            });
    }
    static ApiRequest api_request(const http::request<http::string_body>& req) {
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
                field(http::field::host)};
    }
    void upgrade(http::request<http::string_body> req) {
        const std::string_view target(req.target().data(), req.target().size());
        const Channel channel = target == "/ws/grid" ? Channel::kGrid
                                : target == "/ws/ui" ? Channel::kUi
                                                     : Channel::kDevice;
        if (channel == Channel::kDevice && target != "/ws/device") {
            ++core_.counters.http_errors;
            return finish();
        }
        UiPrincipal ui;
        if (channel == Channel::kUi && !open_ui(req, &ui)) return;
        beast::get_lowest_layer(stream_).expires_never();
        const ConnectionId id = core_.next_id++;
        std::string leftover = beast::buffers_to_string(buffer_.data());
        auto ws = std::make_shared<WsSession<Stream>>(core_, std::move(stream_), std::move(slot_),
                                                      id, channel, std::move(ui));
        core_.sessions[id] = ws;
        ws->run(std::move(req), std::move(leftover));
    }
    // The dashboard's stream: a signed-in session or a bearer token of a viewer or an
    // operator, and from the server's own page when a browser opens it (another site's page
    // could otherwise open it with the operator's cookie). Refused with an HTTP error.
    bool open_ui(const http::request<http::string_body>& req, UiPrincipal* ui) {
        const ApiRequest r = api_request(req);
        const Caller c = caller_of(core_, r);
        const char* why = nullptr;
        if (!c.role || *c.role == Role::kGrid)
            why = "sign in first (or give a viewer or operator token)";
        else if (!r.origin.empty() && !same_origin(core_, r))
            why = "the live stream opens from this server's own page only";
        if (why) {
            ++core_.counters.http_errors;
            auto res = std::make_shared<http::response<http::string_body>>(
                c.role ? http::status::forbidden : http::status::unauthorized, req.version());
            res->set(http::field::content_type, "application/json");
            res->keep_alive(false);
            res->body() = fmt::format("{{\"error\":\"{}\"}}\n", why);
            res->prepare_payload();
            http::async_write(stream_, *res,
                              [self = this->shared_from_this(), res](
                                  beast::error_code, std::size_t) { self->finish(); });
            return false;
        }
        if (c.by_session)
            ui->session_id = std::string(cookie_value(r.cookie, kSessionCookie));
        else
            ui->token = std::string(
                r.authorization.substr(std::min<std::size_t>(7, r.authorization.size())));
        return true;
    }
    void finish() {
        beast::error_code ec;
        beast::get_lowest_layer(stream_).socket().shutdown(tcp::socket::shutdown_both, ec);
        beast::get_lowest_layer(stream_).close();
    }

    ServerCore& core_;
    Stream stream_;
    ConnectionSlot slot_;
    beast::flat_buffer buffer_;
    std::optional<http::request_parser<http::string_body>> parser_;
};

using TlsStream = beast::ssl_stream<beast::tcp_stream>;

/// Starts a session on an accepted socket: over TLS (after the handshake) when the server
/// has a certificate, plain otherwise.
inline void start_connection(ServerCore& core, tcp::socket socket) {
    ConnectionSlot slot(&core.counters);
    beast::tcp_stream tcp(std::move(socket));
    if (!core.tls) {
        std::make_shared<HttpSession<beast::tcp_stream>>(core, std::move(tcp), std::move(slot))
            ->run();
        return;
    }
    auto stream = std::make_shared<TlsStream>(std::move(tcp), *core.tls);
    beast::get_lowest_layer(*stream).expires_after(seconds(core.options.io_timeout_s));
    auto owned = std::make_shared<ConnectionSlot>(std::move(slot));
    stream->async_handshake(ssl::stream_base::server, [&core, stream, owned](beast::error_code ec) {
        if (ec) {
            ++core.counters.tls_failures;
            beast::error_code ignored;
            beast::get_lowest_layer(*stream).socket().close(ignored);
            return;
        }
        std::make_shared<HttpSession<TlsStream>>(core, std::move(*stream), std::move(*owned))
            ->run();
    });
}

}  // namespace packetgrid::net::detail
