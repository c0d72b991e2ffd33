// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the operator's channel, plain HTTP requests (docs/protocol.md,
// "Endpoints"; docs/dashboard.md): the dashboard's page and files, signing in, the state
// (viewer), a VPP's reference and the grid's controllers (operator). The routes themselves are
// operator_api.hpp's, a function of the request alone; this channel is what they reach.

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "packetgrid/net/detail/channel.hpp"
#include "packetgrid/net/detail/grid_channel.hpp"
#include "packetgrid/net/detail/operator_api.hpp"
#include "packetgrid/net/detail/served_hubs.hpp"
#include "packetgrid/net/detail/server_clock.hpp"
#include "packetgrid/net/detail/ui_feed.hpp"
#include "packetgrid/net/detail/ui_logins.hpp"

namespace packetgrid::net::detail {

/// What the operator's channel needs of the rest of the server.
struct ApiChannelParts {
    std::vector<ServedHub>* hubs = nullptr;
    const ServerClock* clock = nullptr;
    UiFeed* feed = nullptr;
    /// The grid side, when this server has one (a shard does not).
    GridChannel* grid = nullptr;
    std::function<std::optional<Role>(std::string_view token)> roles;
    /// GET /api/state's JSON.
    std::function<std::string()> state_json;
    /// GET /readyz: empty when ready, why not otherwise.
    std::function<std::string()> not_ready;
    std::function<bool(const std::string& command, std::string* why)> check_command;
    std::filesystem::path web_root;
    bool tls = false;
};

class ApiChannel final : public Channel, public OperatorApi {
  public:
    explicit ApiChannel(ApiChannelParts parts) : parts_(std::move(parts)) {}

    /// The operator's routes and the dashboard's files; any other request is not this
    /// channel's.
    std::optional<HttpReply> http(const HttpRequestView& r) override {
        return handle_api(*this, r);
    }

    std::optional<Role> role_of(std::string_view token) override { return parts_.roles(token); }
    std::string state_json() override { return parts_.state_json(); }
    std::string not_ready_because() override {
        return parts_.not_ready ? parts_.not_ready() : std::string();
    }
    ReferenceOutcome set_reference(const std::string& vpp, double p_ref_mw) override;
    bool check_command(const std::string& command, std::string* why) override;
    std::size_t forward_control(const std::string& command) override;
    std::optional<std::string> web_file(std::string_view name) override;
    UiLogins& logins() override { return logins_; }
    bool serves_tls() const override { return parts_.tls; }

  private:
    ApiChannelParts parts_;
    UiLogins logins_{UiLogins::Options{}};
};

}  // namespace packetgrid::net::detail
