// SPDX-License-Identifier: MIT
#include "hil_broker.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/credentials.hpp"
#include "packetgrid/net/loopback_ports.hpp"

namespace pg = packetgrid;
namespace fs = std::filesystem;

namespace {

// Created 0600, never through a symbolic link, replacing nothing: it holds passwords.
void write_private_file(const fs::path& file, const std::string& text) {
    const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
    const bool ok =
        fd >= 0 && ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
    const int err = errno;
    if (fd >= 0) ::close(fd);
    if (!ok)
        throw pg::core::IoError(
            fmt::format("hil: cannot write {} ({})", file.string(), std::strerror(err)));
}

}  // namespace

LocalBroker plan_local_broker(const fs::path& dir,
                              const std::string& nats_server,
                              const LocalBrokerPlan& plan) {
    LocalBroker b;
    std::vector<std::uint16_t> routes;
    for (int i = 0; i < plan.nodes; ++i) {
        b.client_ports.push_back(pg::net::free_loopback_port());
        routes.push_back(pg::net::free_loopback_port());
    }
    if (plan.mqtt) b.mqtt_port = pg::net::free_loopback_port();
    const std::string users = pg::hil::nats_authorization(plan.users);
    const std::string route_password = pg::net::random_token();
    for (int i = 0; i < plan.nodes; ++i) {
        std::string conf = fmt::format("server_name: packetgrid_hil_{}\nlisten: \"127.0.0.1:{}\"\n",
                                       i, b.client_ports[static_cast<std::size_t>(i)]);
        // The MQTT listener needs JetStream (its sessions) and a server name.
        if (plan.mqtt)
            conf += fmt::format(
                "jetstream {{ store_dir: \"{}\" }}\nmqtt {{ listen: \"127.0.0.1:{}\" }}\n",
                (dir / fmt::format("jetstream-{}", i)).string(), b.mqtt_port);
        if (plan.nodes > 1) {
            std::string others;
            for (int j = 0; j < plan.nodes; ++j)
                if (j != i)
                    others += fmt::format("{}\"nats://route:{}@127.0.0.1:{}\"",
                                          others.empty() ? "" : ", ", route_password,
                                          routes[static_cast<std::size_t>(j)]);
            conf += fmt::format(
                "cluster {{\n  name: packetgrid\n  listen: \"127.0.0.1:{}\"\n"
                "  authorization {{ user: route, password: \"{}\" }}\n  routes: [{}]\n}}\n",
                routes[static_cast<std::size_t>(i)], route_password, others);
        }
        conf += users;
        const fs::path file = dir / fmt::format("nats-{}.conf", i);
        write_private_file(file, conf);
        b.node_commands.push_back({nats_server, "-c", file.string()});
        b.url += fmt::format("{}nats://127.0.0.1:{}", i ? "," : "",
                             b.client_ports[static_cast<std::size_t>(i)]);
    }
    return b;
}

std::vector<std::string> broker_identity_env(const pg::hil::BrokerUser& user) {
    return {"PACKETGRID_NATS_USER=" + user.name, "PACKETGRID_NATS_PASSWORD=" + user.password};
}
