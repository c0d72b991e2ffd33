// SPDX-License-Identifier: MIT
#include "closed_port.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <stdexcept>

namespace packetgrid::testing {

ClosedPort::ClosedPort() : fd_(socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0)) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof a;
    if (fd_ < 0 || bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
        getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
        if (fd_ >= 0) close(fd_);
        throw std::runtime_error("ClosedPort: cannot bind a loopback port");
    }
    port_ = ntohs(a.sin_port);
}

ClosedPort::~ClosedPort() {
    close(fd_);
}

std::string ClosedPort::address() const {
    return "127.0.0.1:" + std::to_string(port_);
}

}  // namespace packetgrid::testing
