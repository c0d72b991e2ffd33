// SPDX-License-Identifier: MIT
#include "packetgrid/net/loopback_ports.hpp"

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/detail/asio.hpp"

namespace packetgrid::net {

std::uint16_t free_loopback_port() {
    asio::io_context ioc;
    tcp::acceptor acceptor(ioc);
    beast::error_code ec;
    const tcp::endpoint any(asio::ip::address_v4::loopback(), 0);
    acceptor.open(any.protocol(), ec);
    if (!ec) acceptor.bind(any, ec);
    const std::uint16_t port = ec ? 0 : acceptor.local_endpoint(ec).port();
    if (ec || port == 0)
        throw core::IoError("no free loopback port: " + (ec ? ec.message() : "none bound"));
    return port;  // the acceptor closes here, releasing the port
}

bool loopback_port_accepts(std::uint16_t port) {
    asio::io_context ioc;
    tcp::socket socket(ioc);
    beast::error_code ec;
    socket.connect(tcp::endpoint(asio::ip::address_v4::loopback(), port), ec);
    return !ec;
}

}  // namespace packetgrid::net
