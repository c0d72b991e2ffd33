// SPDX-License-Identifier: MIT
#pragma once
// A real nats-server (Debian's, installed by tools/install-deps.sh) on a loopback port,
// started and killed by a test.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include "packetgrid/net/nats_connection.hpp"

namespace packetgrid::net::testing {

inline std::string nats_server_binary() {
    for (const char* p : {"/usr/sbin/nats-server", "/usr/bin/nats-server"})
        if (std::filesystem::exists(p)) return p;
    return "nats-server";
}

inline std::string nats_url(int port) {
    return "nats://127.0.0.1:" + std::to_string(port);
}

// One nats-server process on a loopback port.
class NatsServer {
  public:
    explicit NatsServer(int port) : port_(port) { start(); }
    ~NatsServer() { stop(); }
    void start() {
        const std::string bin = nats_server_binary(), p = std::to_string(port_);
        pid_ = fork();
        if (pid_ == 0) {
            freopen("/dev/null", "w", stderr);
            execl(bin.c_str(), bin.c_str(), "-a", "127.0.0.1", "-p", p.c_str(),
                  static_cast<char*>(nullptr));
            _exit(127);
        }
        // Ready once a client connects (the server needs some 10-100 ms).
        for (int i = 0; i < 200; ++i) {
            std::this_thread::sleep_for(std::chrono::milliseconds(20));
            try {
                NatsOptions o;
                o.url = nats_url(port_);
                o.connect_timeout_s = 0.2;
                NatsConnection probe(o);
                return;
            } catch (const BrokerError&) {
            }
        }
        FAIL() << "nats-server did not start on port " << port_ << " (" << bin << ")";
    }
    void stop() {
        if (pid_ <= 0) return;
        kill(pid_, SIGKILL);
        waitpid(pid_, nullptr, 0);
        pid_ = -1;
    }

  private:
    int port_;
    pid_t pid_ = -1;
};

}  // namespace packetgrid::net::testing
