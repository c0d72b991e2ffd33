// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the VPP server's state and logic on its network thread, which
// the sessions (server_sessions.hpp) call into. Everything here runs on that one thread.

#include <atomic>
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <unordered_map>
#include <vector>

#include "packetgrid/net/credentials.hpp"
#include "packetgrid/net/detail/asio.hpp"
#include "packetgrid/net/detail/operator_api.hpp"
#include "packetgrid/net/detail/state_store.hpp"
#include "packetgrid/net/detail/tls.hpp"
#include "packetgrid/net/detail/ui_feed.hpp"
#include "packetgrid/net/detail/ui_logins.hpp"
#include "packetgrid/net/device_hub.hpp"
#include "packetgrid/net/vpp_server.hpp"

namespace packetgrid::net::detail {

/// A session as the core sees it.
class Session {
  public:
    virtual ~Session() = default;
    /// Queues a frame for writing now; `then_close` closes once the queue has drained.
    virtual void send_now(std::string frame, bool then_close) = 0;
    virtual void close() = 0;
    /// Bytes queued and not yet written.
    virtual std::size_t queued_bytes() const = 0;
};

/// What a WebSocket at the server is for: devices (/ws/device), the grid process (/ws/grid)
/// or the dashboard's live stream (/ws/ui).
enum class Channel { kDevice, kGrid, kUi };

/// Who opened a dashboard stream: a signed-in session (its cookie) or a bearer token. Its
/// role is checked again at each control, so a stream outlives neither its session nor a
/// revoked token's rights.
struct UiPrincipal {
    std::string session_id, token;
};

/// A UI message (the page's controls) at most, bytes: a command is a few hundred.
inline constexpr std::size_t kMaxUiMessageBytes = 4096;

/// What a device frame earned: the reply frame (may be empty) and whether to close.
struct DeviceFrameResult {
    std::string reply;
    bool close = false;
    bool durable = false;  ///< the reply must wait until the state is written
};

/// A connection's place among max_connections, held by its session for its whole life.
struct ConnectionSlot {
    ServerCounters* counters = nullptr;
    explicit ConnectionSlot(ServerCounters* c) : counters(c) { ++counters->connections_open; }
    ConnectionSlot(ConnectionSlot&& o) noexcept : counters(o.counters) { o.counters = nullptr; }
    ConnectionSlot(const ConnectionSlot&) = delete;
    ~ConnectionSlot() {
        if (counters) --counters->connections_open;
    }
};

class ServerCore final : public OperatorApi {
  public:
    ServerCore(const VppServerOptions& options, const std::vector<const pem::Coordinator*>& warm);
    ~ServerCore();

    VppServerOptions options;
    asio::io_context ioc{1};
    tcp::acceptor acceptor{ioc};
    asio::steady_timer accept_retry{ioc}, tick_timer{ioc}, credential_timer{ioc};
    std::optional<ssl::context> tls;
    std::vector<std::unique_ptr<DeviceHub>> hubs;
    std::vector<std::unique_ptr<asio::steady_timer>> period_timers;
    std::vector<std::string> latest_state;  // per hub, for a grid side that connects late
    ServerCounters counters;
    std::unordered_map<ConnectionId, std::weak_ptr<Session>> sessions, grid_sessions;
    ConnectionId next_id = 1;
    std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
    TimeBase base;
    std::shared_ptr<const Credentials> credentials;
    std::unique_ptr<CredentialStore> credential_store;
    std::int64_t credential_version = 0;
    std::unique_ptr<StateStore> state;
    double downtime_s = 0.0;  // since the state was last written, when it was restored
    bool restored = false;
    std::size_t queued_bytes_total = 0;
    std::string failure;  // why the server stopped itself (a state it cannot write)
    // Scale-out: the broker, and the thread that moves its messages onto the network thread.
    std::unique_ptr<NatsConnection> broker;
    std::thread broker_reader;
    std::atomic<bool> broker_stop{false};
    // Device links through the broker, by up subject: a connection as the hubs see it.
    struct BrokerLink {
        ConnectionId id = 0;
        std::shared_ptr<Session> session;
        int hub = -1;
        bool authenticated = false;
    };
    std::unordered_map<std::string, BrokerLink> broker_links;
    // The dashboard: its sign-ins, what its live stream carries and the streams open.
    UiLogins ui_logins{UiLogins::Options{}};
    UiFeed ui_feed;
    std::unordered_map<ConnectionId, std::weak_ptr<Session>> ui_sessions;
    std::int64_t ui_frames_skipped = 0;  // a stream still writing the last ones skips a frame

    double now_s() const {
        return options.speed *
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    int hub_index(const std::string& vpp) const;

    /// Binds, restores the state, arms the timers and accepts.
    void open();
    void accept();

    /// A device frame from connection `c`; `hub` is the connection's VPP (-1 before its
    /// first hello), `authenticated` whether a device of it said hello successfully.
    DeviceFrameResult on_device_frame(
        ConnectionId c, std::string_view text, bool admitted, int* hub, bool* authenticated);
    /// A grid frame; the reply ("" for none). `welcomed` on a successful hello; `close` when
    /// the client is not the grid's and is to be let go.
    std::string on_grid_frame(ConnectionId c, std::string_view text, bool* welcomed, bool* close);
    void connection_closed(ConnectionId c);

    /// Sends `frame` to `s`, after the state is written if `durable` and there is a state.
    void deliver(const std::shared_ptr<Session>& s,
                 std::string frame,
                 bool durable,
                 bool then_close);
    /// Writes what changed to the state (one transaction) and sends the frames held for it.
    /// A registration or packet change is always written first; sequence marks alone and
    /// the counters wait for a `full` write (each period, at stop) or one second, so that a
    /// batch of denies costs no transaction.
    void flush(bool full = false);
    void dispatch(AddressedReplies& replies);
    /// Sends the hubs' new states to the grid side and their broker messages to the broker.
    void publish();
    /// Scale-out: connects to the broker (throws BrokerError naming the URL), subscribes
    /// each hub to its subjects and starts the reader; close_broker() stops it.
    void open_broker();
    void close_broker();
    void on_broker_message(const BrokerMessage& m);
    /// A device frame that came through the broker (an MQTT device's up topic).
    void on_broker_device_frame(const BrokerMessage& m);
    void send_to_grid(const std::string& frame);
    /// The role of a dashboard stream's principal now (nullopt: expired or revoked).
    std::optional<Role> ui_role(const UiPrincipal& who);
    /// A message from a dashboard stream (a control or a reference); the reply to it.
    std::string on_ui_frame(const UiPrincipal& who, std::string_view text);
    /// This tick's frame to every open dashboard stream (docs/dashboard.md).
    void send_ui_frames();

    // OperatorApi
    std::optional<Role> role_of(std::string_view token) override;
    std::string state_json() override;
    bool set_reference(const std::string& vpp, double p_ref_mw) override;
    bool check_command(const std::string& command, std::string* why) override;
    std::size_t forward_control(const std::string& command) override;
    std::optional<std::string> web_file(std::string_view name) override;
    UiLogins& logins() override { return ui_logins; }
    bool serves_tls() const override { return tls.has_value(); }

  private:
    void schedule_period(std::size_t hub, std::int64_t period);
    void schedule_tick();
    void schedule_credential_check();
    void restore_state();
    void fail(const std::string& why);
    void note_device_errors(const std::vector<ServerMessage>& replies, int hub);
    void note_incomplete(const std::string& vpp, const PublishedState& p);

    struct Held {
        std::weak_ptr<Session> session;
        std::string frame;
        bool then_close;
    };
    std::vector<Held> held_;
    bool flush_posted_ = false;
    double full_write_wall_s_ = 0.0;      // wall time of the last write with sequence marks
    std::vector<ServerMessage> replies_;  // reused per frame
    std::int64_t incomplete_unlogged_ = 0, broker_refusals_logged_ = 0;
    double incomplete_logged_wall_s_ = -1e300;
};

}  // namespace packetgrid::net::detail
