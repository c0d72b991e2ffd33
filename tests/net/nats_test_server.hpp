// SPDX-License-Identifier: MIT
#pragma once
// A real nats-server (Debian's, installed by tools/install-deps.sh) on a loopback port the
// system picks, started and killed by a test: the ports are read back from its log, so
// tests running side by side never meet on one.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "child_process.hpp"
#include "packetgrid/net/nats_connection.hpp"

namespace packetgrid::net::testing {

inline std::string nats_server_binary() {
    for (const char* p : {"/usr/sbin/nats-server", "/usr/bin/nats-server"})
        if (std::filesystem::exists(p)) return p;
    return "nats-server";
}

// What a NATS test waits at most for a flush, a message or a connection: it only bounds a
// hang (each takes milliseconds), so it is generous enough for a busy machine.
constexpr double kNatsDeadlineS = 30.0;

inline std::string nats_url(int port) {
    return "nats://127.0.0.1:" + std::to_string(port);
}

// One nats-server process on loopback.
class NatsServer {
  public:
    /// `cluster`: also a cluster listener, with routes to `routes` (the cluster_port() of
    /// nodes started before), one node of a loopback cluster.
    explicit NatsServer(bool cluster = false, std::vector<int> routes = {})
        : cluster_(cluster), routes_(std::move(routes)) {
        start();
    }
    /// A single node with a configuration file holding `config` (users, permissions); the
    /// port still the system's pick.
    static std::unique_ptr<NatsServer> with_config(const std::string& config) {
        auto s = std::unique_ptr<NatsServer>(new NatsServer(Deferred{}));
        s->config_file_ = log_path().replace_extension(".conf");
        std::ofstream(s->config_file_) << config;
        s->start();
        return s;
    }
    ~NatsServer() {
        stop();
        if (!config_file_.empty()) std::filesystem::remove(config_file_);
    }
    NatsServer(const NatsServer&) = delete;
    NatsServer& operator=(const NatsServer&) = delete;

    int port() const { return port_; }
    int cluster_port() const { return cluster_port_; }
    std::string url() const { return nats_url(port_); }

    /// Starts the server: on ports the system picks the first time, on the same ones again
    /// after stop() (its clients reconnect to where it was).
    void start() {
        std::vector<std::string> args = {nats_server_binary(), "-a", "127.0.0.1", "-p",
                                         port_ ? std::to_string(port_) : "-1"};
        if (!config_file_.empty()) args.insert(args.end(), {"-c", config_file_.string()});
        if (cluster_) {
            args.insert(args.end(), {"--cluster_name", "pg", "--cluster",
                                     nats_url(cluster_port_ ? cluster_port_ : -1)});
            std::string routes;
            for (int r : routes_) {
                if (!routes.empty()) routes.push_back(',');
                routes += nats_url(r);
            }
            if (!routes.empty()) args.insert(args.end(), {"--routes", routes});
        }
        process_ = std::make_unique<packetgrid::testing::ChildProcess>(args, log_path());
        const auto client =
            process_->await_match(R"(Listening for client connections on [^ ]*:(\d+))");
        const auto route =
            cluster_ ? process_->await_match(R"(Listening for route connections on [^ ]*:(\d+))")
                     : std::optional<std::vector<std::string>>(std::vector<std::string>{"", "0"});
        if (!client || !route || !process_->await_match("Server is ready")) {
            ADD_FAILURE() << "nats-server did not start:\n" << process_->log();
            return;
        }
        port_ = std::stoi((*client)[1]);
        cluster_port_ = std::stoi((*route)[1]);
    }
    void stop() { process_.reset(); }
    /// The groups of the first match of `pattern` in the server's log (ChildProcess).
    std::optional<std::vector<std::string>> await_log(const std::string& pattern) {
        return process_ ? process_->await_match(pattern) : std::nullopt;
    }

  private:
    struct Deferred {};
    explicit NatsServer(Deferred) : cluster_(false) {}
    static std::filesystem::path log_path() {
        static std::atomic<int> count{0};
        return std::filesystem::temp_directory_path() /
               ("pg-nats-" + std::to_string(getpid()) + "-" + std::to_string(count++) + ".log");
    }

    bool cluster_;
    std::vector<int> routes_;
    std::filesystem::path config_file_;
    int port_ = 0, cluster_port_ = 0;
    std::unique_ptr<packetgrid::testing::ChildProcess> process_;
};

}  // namespace packetgrid::net::testing
