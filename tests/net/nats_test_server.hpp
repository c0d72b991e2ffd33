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
#include <vector>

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
    /// `cluster_port` > 0: also a cluster listener there, with routes to `routes` (other
    /// nodes' cluster ports), one node of a loopback cluster.
    explicit NatsServer(int port, int cluster_port = 0, std::vector<int> routes = {})
        : port_(port), cluster_port_(cluster_port), routes_(std::move(routes)) {
        start();
    }
    ~NatsServer() { stop(); }
    void start() {
        const std::string bin = nats_server_binary();
        std::vector<std::string> args = {bin, "-a", "127.0.0.1", "-p", std::to_string(port_)};
        if (cluster_port_ > 0) {
            std::string routes;
            for (int r : routes_) {
                if (!routes.empty()) routes.push_back(',');
                routes.append("nats://127.0.0.1:").append(std::to_string(r));
            }
            args.insert(args.end(),
                        {"--cluster_name", "pg", "--cluster",
                         "nats://127.0.0.1:" + std::to_string(cluster_port_), "--routes", routes});
        }
        pid_ = fork();
        if (pid_ == 0) {
            freopen("/dev/null", "w", stderr);
            std::vector<char*> argv;
            for (auto& a : args) argv.push_back(a.data());
            argv.push_back(nullptr);
            execv(bin.c_str(), argv.data());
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
    int port_, cluster_port_;
    std::vector<int> routes_;
    pid_t pid_ = -1;
};

}  // namespace packetgrid::net::testing
