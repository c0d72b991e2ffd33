// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the dashboard's live stream, /ws/ui (docs/dashboard.md, "The
// live stream"). A signed-in session (its cookie) or a viewer's or operator's bearer token
// opens it from the server's own page; every 100 ms each stream gets a frame (ui_feed.hpp);
// an operator's stream may send the page's controls. A stream's role is checked again at
// each control and before each frame, so a stream outlives neither its session (a sign-out,
// its expiry) nor a revoked token's rights: it is told why and closed.

#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <unordered_map>

#include "packetgrid/net/detail/asio.hpp"
#include "packetgrid/net/detail/channel.hpp"
#include "packetgrid/net/detail/grid_channel.hpp"
#include "packetgrid/net/detail/operator_api.hpp"
#include "packetgrid/net/detail/server_clock.hpp"
#include "packetgrid/net/detail/ui_feed.hpp"

namespace packetgrid::net::detail {

/// A UI message (the page's controls) at most, bytes: a command is a few hundred.
inline constexpr std::size_t kMaxUiMessageBytes = 4096;

/// Who opened a dashboard stream: a signed-in session (its cookie) or a bearer token.
struct UiPrincipal {
    std::string session_id, token;
};

class UiChannel final : public Channel {
  public:
    /// `api` checks roles and applies the controls; `describe` fills a frame's "vpp" and
    /// "server" views; `grid` (may be null) says whether a grid process is connected.
    UiChannel(asio::io_context& ioc,
              OperatorApi& api,
              UiFeed& feed,
              const ServerClock& clock,
              double max_messages_per_s,
              std::function<void(nlohmann::ordered_json& view)> describe,
              const GridChannel* grid);

    /// /ws/ui, refused with 401 or 403 without a signed-in session or token, or from
    /// another site's page.
    Upgrade upgrade(const HttpRequestView& r) override;
    /// Starts the 100 ms frames.
    void open() override;
    void close() override;

  private:
    class UiPeer;
    /// The role of a stream's principal now (nullopt: expired or revoked).
    std::optional<Role> role(const UiPrincipal& who);
    /// A message from a stream (a control or a reference); the reply to it.
    std::string on_frame(const UiPrincipal& who, std::string_view text);
    void send_frames();
    /// Closes the streams whose principal no longer has a role; true if any is left.
    bool drop_signed_out();
    void schedule();

    struct Stream {
        std::weak_ptr<Session> session;
        UiPrincipal who;
    };

    asio::steady_timer timer_;
    OperatorApi& api_;
    UiFeed& feed_;
    const ServerClock& clock_;
    double max_messages_per_s_;
    std::function<void(nlohmann::ordered_json&)> describe_;
    const GridChannel* grid_;
    std::unordered_map<SessionId, Stream> streams_;
    std::int64_t frames_skipped_ = 0;  // a stream still writing the last ones skips a frame
};

}  // namespace packetgrid::net::detail
