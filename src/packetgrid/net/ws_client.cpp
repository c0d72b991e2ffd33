// SPDX-License-Identifier: MIT
#include "packetgrid/net/ws_client.hpp"

#include <fmt/format.h>

#include <chrono>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/detail/asio.hpp"

namespace packetgrid::net {

namespace {
std::chrono::steady_clock::duration seconds(double s) {
    return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(s));
}

// Runs the context until `done` or the timeout; a pending operation is then cancelled and
// its handler run, so the stream is left in a known state.
bool run_until(asio::io_context& ioc, const bool& done, double timeout_s, tcp::socket& socket) {
    ioc.restart();
    const auto deadline = std::chrono::steady_clock::now() + seconds(timeout_s);
    while (!done && std::chrono::steady_clock::now() < deadline) ioc.run_one_until(deadline);
    if (done) return true;
    beast::error_code ec;
    socket.cancel(ec);
    ioc.restart();
    while (ioc.run_one() > 0) {
    }
    return false;
}
}  // namespace

struct WsClient::Impl {
    asio::io_context ioc{1};
    websocket::stream<tcp::socket> ws{ioc};
    beast::flat_buffer buffer;
    std::string where;
    bool open = false;
    tcp::socket& socket() { return ws.next_layer(); }
};

WsClient::WsClient() : impl_(std::make_unique<Impl>()) {}
WsClient::~WsClient() {
    if (impl_ && impl_->open) close();
}
WsClient::WsClient(WsClient&&) noexcept = default;
WsClient& WsClient::operator=(WsClient&&) noexcept = default;

void WsClient::connect(const std::string& host,
                       std::uint16_t port,
                       const std::string& target,
                       double timeout_s) {
    auto& im = *impl_;
    im.where = fmt::format("ws://{}:{}{}", host, port, target);
    beast::error_code ec;
    const auto address = asio::ip::make_address(host, ec);
    if (ec) throw core::IoError(fmt::format("{}: bad address", im.where));
    bool done = false;
    beast::error_code result;
    im.socket().async_connect(tcp::endpoint(address, port), [&](beast::error_code e) {
        result = e;
        done = true;
    });
    if (!run_until(im.ioc, done, timeout_s, im.socket()))
        throw core::IoError(fmt::format("{}: connect timed out", im.where));
    if (result)
        throw core::IoError(fmt::format("{}: cannot connect: {}", im.where, result.message()));
    im.socket().set_option(tcp::no_delay(true), ec);
    done = false;
    im.ws.async_handshake(fmt::format("{}:{}", host, port), target, [&](beast::error_code e) {
        result = e;
        done = true;
    });
    if (!run_until(im.ioc, done, timeout_s, im.socket()))
        throw core::IoError(fmt::format("{}: handshake timed out", im.where));
    if (result)
        throw core::IoError(fmt::format("{}: handshake failed: {}", im.where, result.message()));
    im.ws.text(true);
    im.open = true;
}

void WsClient::send(const std::string& text, double timeout_s) {
    auto& im = *impl_;
    bool done = false;
    beast::error_code result;
    im.ws.async_write(asio::buffer(text), [&](beast::error_code e, std::size_t) {
        result = e;
        done = true;
    });
    if (!run_until(im.ioc, done, timeout_s, im.socket())) {
        im.open = false;
        throw core::IoError(fmt::format("{}: send timed out", im.where));
    }
    if (result) {
        im.open = false;
        throw core::IoError(fmt::format("{}: send failed: {}", im.where, result.message()));
    }
}

std::optional<std::string> WsClient::receive(double timeout_s) {
    auto& im = *impl_;
    bool done = false;
    beast::error_code result;
    im.ws.async_read(im.buffer, [&](beast::error_code e, std::size_t) {
        result = e;
        done = true;
    });
    if (!run_until(im.ioc, done, timeout_s, im.socket())) {
        // A cancelled read leaves a Beast stream unusable: the connection is given up.
        im.open = false;
        return std::nullopt;
    }
    if (result) {
        im.open = false;
        throw core::IoError(fmt::format("{}: connection closed: {}", im.where, result.message()));
    }
    std::string text = beast::buffers_to_string(im.buffer.data());
    im.buffer.consume(im.buffer.size());
    return text;
}

void WsClient::close() {
    auto& im = *impl_;
    if (!im.open) return;
    im.open = false;
    bool done = false;
    im.ws.async_close(websocket::close_code::normal, [&](beast::error_code) { done = true; });
    run_until(im.ioc, done, 1.0, im.socket());
    beast::error_code ec;
    im.socket().close(ec);
}

bool WsClient::is_open() const {
    return impl_->open;
}

int WsClient::close_code() const {
    return static_cast<int>(impl_->ws.reason().code);
}

HttpResponse http_request(const HttpRequest& r) {
    const std::string where = fmt::format("http://{}:{}{}", r.host, r.port, r.target);
    beast::error_code ec;
    const auto address = asio::ip::make_address(r.host, ec);
    if (ec) throw core::IoError(where + ": bad address");
    http::request<http::string_body> req(http::string_to_verb(r.method), r.target, 11);
    req.set(http::field::host, r.host);
    req.set(http::field::content_type, "application/json");
    if (!r.bearer_token.empty()) req.set(http::field::authorization, "Bearer " + r.bearer_token);
    req.body() = r.body;
    req.prepare_payload();
    // Asynchronous operations, because only those honour the stream's timeout.
    asio::io_context ioc;
    beast::tcp_stream stream(ioc);
    beast::flat_buffer buffer;
    http::response<http::string_body> res;
    const char* stage = "cannot connect";
    stream.expires_after(seconds(r.timeout_s));
    stream.async_connect(tcp::endpoint(address, r.port), [&](beast::error_code e) {
        if ((ec = e)) return;
        stage = "send failed";
        stream.expires_after(seconds(r.timeout_s));
        http::async_write(stream, req, [&](beast::error_code we, std::size_t) {
            if ((ec = we)) return;
            stage = "no response";
            stream.expires_after(seconds(r.timeout_s));
            http::async_read(stream, buffer, res,
                             [&](beast::error_code re, std::size_t) { ec = re; });
        });
    });
    ioc.run();
    if (ec) throw core::IoError(fmt::format("{}: {}: {}", where, stage, ec.message()));
    stream.socket().shutdown(tcp::socket::shutdown_both, ec);
    return HttpResponse{static_cast<int>(res.result_int()), res.body()};
}

}  // namespace packetgrid::net
