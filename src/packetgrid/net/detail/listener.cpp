// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/listener.hpp"

#include <fmt/format.h>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/detail/server_sessions.hpp"

namespace packetgrid::net::detail {

namespace {

using TlsStream = beast::ssl_stream<beast::tcp_stream>;

// A session on an accepted socket: over TLS (after the handshake) when the server has a
// certificate, plain otherwise.
void start_connection(Listener& listener, ssl::context* tls, tcp::socket socket) {
    ConnectionSlot slot(&listener.counters());
    beast::tcp_stream tcp(std::move(socket));
    if (tls == nullptr) {
        std::make_shared<HttpSession<beast::tcp_stream>>(listener, std::move(tcp), std::move(slot))
            ->run();
        return;
    }
    auto stream = std::make_shared<TlsStream>(std::move(tcp), *tls);
    beast::get_lowest_layer(*stream).expires_after(seconds(listener.options().io_timeout_s));
    auto owned = std::make_shared<ConnectionSlot>(std::move(slot));
    stream->async_handshake(ssl::stream_base::server, [&listener, stream,
                                                       owned](beast::error_code ec) {
        if (ec) {
            ++listener.counters().tls_failures;
            beast::error_code ignored;
            beast::get_lowest_layer(*stream).socket().close(ignored);
            return;
        }
        std::make_shared<HttpSession<TlsStream>>(listener, std::move(*stream), std::move(*owned))
            ->run();
    });
}

}  // namespace

Listener::Listener(asio::io_context& ioc,
                   const ListenerOptions& o,
                   ssl::context* tls,
                   Router& router)
    : options_(o), tls_(tls), router_(router), acceptor_(ioc), accept_retry_(ioc) {}

Listener::~Listener() = default;

void Listener::open() {
    beast::error_code ec;
    const auto address = asio::ip::make_address(options_.address, ec);
    if (ec) throw core::ConfigError(fmt::format("vpp server: bad address '{}'", options_.address));
    const tcp::endpoint ep(address, options_.port);
    acceptor_.open(ep.protocol(), ec);
    if (!ec) acceptor_.set_option(asio::socket_base::reuse_address(true), ec);
    if (!ec) acceptor_.bind(ep, ec);
    if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
    if (ec)
        throw core::IoError(fmt::format("vpp server: cannot listen on {}:{}: {}", options_.address,
                                        options_.port, ec.message()));
    accept();
}

void Listener::accept() {
    acceptor_.async_accept([this](beast::error_code ec, tcp::socket socket) {
        if (ec == asio::error::operation_aborted) return;
        if (ec) {
            // Out of descriptors (EMFILE) and the like: wait before trying again rather than
            // spin on an error that persists.
            ++counters_.accept_errors;
            accept_retry_.expires_after(std::chrono::milliseconds(100));
            accept_retry_.async_wait([this](beast::error_code e) {
                if (!e) accept();
            });
            return;
        }
        if (static_cast<std::size_t>(counters_.connections_open) >= options_.max_connections) {
            ++counters_.connections_refused;
            socket.close(ec);
        } else {
            ++counters_.connections_accepted;
            socket.set_option(tcp::no_delay(true), ec);
            start_connection(*this, tls_, std::move(socket));
        }
        accept();
    });
}

void Listener::close() {
    beast::error_code ec;
    acceptor_.close(ec);
    accept_retry_.cancel();
    for (auto& [id, s] : sessions_)
        if (auto p = s.lock()) p->close();
}

std::uint16_t Listener::port() const {
    beast::error_code ec;
    return acceptor_.local_endpoint(ec).port();
}

}  // namespace packetgrid::net::detail
