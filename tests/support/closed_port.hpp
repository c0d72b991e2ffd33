// SPDX-License-Identifier: MIT
#pragma once
// A loopback port where nothing listens, for tests of a peer that is down: a socket bound to
// a port the system picks and never listening, so a connection there is refused, and no
// other process can listen there while the test holds it.

#include <cstdint>
#include <string>

namespace packetgrid::testing {

class ClosedPort {
  public:
    ClosedPort();
    ~ClosedPort();
    ClosedPort(const ClosedPort&) = delete;
    ClosedPort& operator=(const ClosedPort&) = delete;

    std::uint16_t port() const { return port_; }
    /// "127.0.0.1:PORT".
    std::string address() const;

  private:
    int fd_ = -1;
    std::uint16_t port_ = 0;
};

}  // namespace packetgrid::testing
