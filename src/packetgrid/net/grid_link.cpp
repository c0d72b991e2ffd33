// SPDX-License-Identifier: MIT
#include "packetgrid/net/grid_link.hpp"

#include <fmt/format.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <future>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"
#include "packetgrid/net/detail/asio.hpp"
#include "packetgrid/net/detail/connector.hpp"

namespace packetgrid::net {

bool GridLinkOptions::is_valid(core::Refusal* why) const {
    const std::uint16_t port = server.port;
    PG_CHECK_OPTION(why, port, port > 0);
    PG_CHECK_OPTION(why, timeout_s, timeout_s > 0.0 && timeout_s <= 3600.0);
    return true;
}

namespace {

using PlainWs = websocket::stream<beast::tcp_stream>;
using TlsWs = websocket::stream<detail::TlsTcpStream>;

// The WebSocket to /ws/grid, on its own network thread; `WS` is plain or over TLS.
template <class WS>
class WebSocketTransport final : public GridTransport {
  public:
    WebSocketTransport(const GridLinkOptions& options, std::optional<ssl::context> tls)
        : where_(options.server.url() + "/ws/grid"), tls_(std::move(tls)), ws_(make_stream()) {
        connect(options);
    }
    ~WebSocketTransport() override {
        asio::post(ioc_, [this] {
            beast::get_lowest_layer(ws_).close();
            ioc_.stop();
        });
        if (thread_.joinable()) thread_.join();
    }
    void start(std::function<void(std::string)> on_frame,
               std::function<void(std::string)> on_failure) override {
        on_frame_ = std::move(on_frame);
        on_failure_ = std::move(on_failure);
        asio::post(ioc_, [this] { read(); });
    }
    void send(std::string text) override {
        asio::post(ioc_, [this, text = std::move(text)]() mutable {
            out_.push_back(std::move(text));
            if (!writing_) write();
        });
    }
    const std::string& where() const override { return where_; }

  private:
    WS make_stream() {
        if constexpr (std::is_same_v<WS, PlainWs>)
            return WS(ioc_);
        else
            return WS(ioc_, *tls_);
    }
    // Connect, TLS and WebSocket handshakes on the network thread, bounded by the timeout.
    void connect(const GridLinkOptions& options) {
        const Endpoint& server = options.server;
        std::promise<std::string> connected;
        auto ready = connected.get_future();
        detail::async_connect(
            ws_.next_layer(), server, options.timeout_s, [&](const detail::ConnectOutcome& c) {
                if (!c) return connected.set_value(c.message());
                ws_.async_handshake(
                    fmt::format("{}:{}", server.host, server.port), "/ws/grid",
                    [&](beast::error_code h) {
                        connected.set_value(h ? "handshake failed: " + h.message() : "");
                    });
            });
        thread_ = std::thread([this] { ioc_.run(); });
        std::string failure = "connect timed out";
        if (ready.wait_for(std::chrono::duration<double>(2.0 * options.timeout_s)) ==
            std::future_status::ready)
            failure = ready.get();
        if (!failure.empty()) {
            asio::post(ioc_, [this] {
                beast::error_code ec;
                beast::get_lowest_layer(ws_).socket().close(ec);
                ioc_.stop();
            });
            thread_.join();
            throw core::IoError(fmt::format("{}: {}", where_, failure));
        }
        ws_.text(true);
    }
    void read() {
        ws_.async_read(buffer_, [this](beast::error_code ec, std::size_t) {
            if (ec) return on_failure_(fmt::format("{}: {}", where_, ec.message()));
            std::string text = beast::buffers_to_string(buffer_.data());
            buffer_.consume(buffer_.size());
            on_frame_(std::move(text));
            read();
        });
    }
    void write() {
        writing_ = true;
        ws_.async_write(asio::buffer(out_.front()), [this](beast::error_code ec, std::size_t) {
            writing_ = false;
            if (ec) return on_failure_(fmt::format("{}: send failed: {}", where_, ec.message()));
            out_.pop_front();
            if (!out_.empty()) write();
        });
    }

    std::string where_;
    asio::io_context ioc_{1};
    // Keeps the network thread running between operations.
    asio::executor_work_guard<asio::io_context::executor_type> work_{ioc_.get_executor()};
    std::optional<ssl::context> tls_;
    WS ws_;
    beast::flat_buffer buffer_;
    std::deque<std::string> out_;  // network thread only
    bool writing_ = false;
    std::function<void(std::string)> on_frame_, on_failure_;
    std::thread thread_;
};

}  // namespace

std::unique_ptr<GridTransport> connect_grid_websocket(const GridLinkOptions& options) {
    core::require_valid(options, "grid link");
    if (!options.server.tls)
        return std::make_unique<WebSocketTransport<PlainWs>>(options, std::nullopt);
    return std::make_unique<WebSocketTransport<TlsWs>>(
        options, detail::client_tls_context(options.server.ca_file));
}

struct GridLink::Impl {
    GridLinkOptions options;
    // Shared with the transport's thread.
    std::mutex mutex;
    std::condition_variable changed;
    bool welcomed = false, lockstep = false;
    std::vector<std::string> vpps;
    std::map<std::string, GridServerMessage> latest;
    std::map<std::string, std::uint64_t> published;  // states of each VPP received
    std::vector<std::string> commands;
    std::string failure;  // why the link is down, empty while up
    // Last: destroyed first, so its thread stops before the state it calls into goes.
    std::unique_ptr<GridTransport> transport;

    const std::string& where() const { return transport->where(); }
    void fail(const std::string& why) {
        std::lock_guard lock(mutex);
        if (failure.empty()) failure = why;
        changed.notify_all();
    }
    void on_frame(const std::string& text) {
        GridServerMessage m;
        std::string why;
        if (!parse_grid_server_message(text, &m, &why))
            return fail(fmt::format("{}: bad message from the server: {}", where(), why));
        std::lock_guard lock(mutex);
        switch (m.type) {
            case GridServerMessage::Type::kWelcome:
                welcomed = true;
                lockstep = m.lockstep;
                vpps = m.vpps;
                break;
            case GridServerMessage::Type::kVppState:
                latest[m.vpp] = m;
                ++published[m.vpp];
                break;
            case GridServerMessage::Type::kControl:
                commands.push_back(m.text);
                break;
            case GridServerMessage::Type::kError:
                if (failure.empty()) failure = where() + ": the server says: " + m.text;
                break;
        }
        changed.notify_all();
    }
    // Waits on `ready` (under the lock) up to the timeout.
    template <typename P>
    void wait(std::unique_lock<std::mutex>& lock, const char* what, P ready) {
        const auto deadline = std::chrono::steady_clock::now() +
                              std::chrono::duration_cast<std::chrono::nanoseconds>(
                                  std::chrono::duration<double>(options.timeout_s));
        if (!changed.wait_until(lock, deadline, [&] { return ready() || !failure.empty(); }))
            throw core::IoError(
                fmt::format("{}: no {} within {} s", where(), what, options.timeout_s));
        if (!ready()) throw core::IoError(failure);
    }
};

GridLink::GridLink(const GridLinkOptions& options)
    : GridLink(connect_grid_websocket(options), options) {}

GridLink::GridLink(std::unique_ptr<GridTransport> transport, const GridLinkOptions& options)
    : impl_(std::make_unique<Impl>()) {
    auto& im = *impl_;
    im.options = core::require_valid(options, "grid link");
    im.transport = std::move(transport);
    im.transport->start([&im](std::string text) { im.on_frame(text); },
                        [&im](std::string why) { im.fail(why); });
    GridMessage hello;
    hello.token = options.token;
    im.transport->send(encode_grid_message(hello));
    std::unique_lock lock(im.mutex);
    im.wait(lock, "welcome", [&] { return im.welcomed; });
}

GridLink::~GridLink() {
    if (impl_) impl_->transport.reset();
}

bool GridLink::lockstep() const {
    return impl_->lockstep;
}
const std::vector<std::string>& GridLink::vpps() const {
    return impl_->vpps;
}

void GridLink::send_reference(const std::string& vpp, std::int64_t step, double p_ref_mw) {
    GridMessage m;
    m.type = GridMessage::Type::kReference;
    m.vpp = vpp;
    m.step = step;
    m.p_ref_mw = p_ref_mw;
    impl_->transport->send(encode_grid_message(m));
}

void GridLink::send_live(std::string_view sample_json) {
    impl_->transport->send(encode_grid_live(sample_json));
}

GridServerMessage GridLink::wait_state(const std::string& vpp, std::int64_t step) {
    auto& im = *impl_;
    std::unique_lock lock(im.mutex);
    im.wait(lock, "VPP state", [&] {
        const auto it = im.latest.find(vpp);
        return it != im.latest.end() && it->second.step >= step;
    });
    return im.latest[vpp];
}

GridServerMessage GridLink::wait_next_state(const std::string& vpp,
                                            std::int64_t step,
                                            std::uint64_t published) {
    auto& im = *impl_;
    std::unique_lock lock(im.mutex);
    im.wait(lock, "VPP state", [&] {
        const auto it = im.latest.find(vpp);
        return it != im.latest.end() && (it->second.step >= step || im.published[vpp] > published);
    });
    return im.latest[vpp];
}

std::uint64_t GridLink::publications(const std::string& vpp) {
    auto& im = *impl_;
    std::lock_guard lock(im.mutex);
    return im.published[vpp];
}

bool GridLink::latest_state(const std::string& vpp, GridServerMessage* out) {
    auto& im = *impl_;
    std::lock_guard lock(im.mutex);
    if (!im.failure.empty()) throw core::IoError(im.failure);
    const auto it = im.latest.find(vpp);
    if (it == im.latest.end()) return false;
    *out = it->second;
    return true;
}

std::vector<std::string> GridLink::take_commands() {
    auto& im = *impl_;
    std::lock_guard lock(im.mutex);
    std::vector<std::string> c;
    c.swap(im.commands);
    return c;
}

RemoteVpp::RemoteVpp(GridLink& link, std::string name, double period_s, std::int64_t devices)
    : link_(link), name_(std::move(name)), period_s_(period_s), devices_(devices) {}

void RemoteVpp::burn_in(const std::atomic<bool>*) {
    const GridServerMessage m = link_.wait_state(name_, 0);
    step_ = m.step;
    report_ = m.report;
}

const pem::VirtualBatteryReport& RemoteVpp::step(double p_ref_mw) {
    if (link_.lockstep()) {
        // The reference answers the state we have; the next state is the period it asked for.
        // The state we have, published again, says the server lost the reference (it was
        // started again; docs/scale-out.md): it goes again.
        GridServerMessage m;
        do {
            const std::uint64_t seen = link_.publications(name_);
            link_.send_reference(name_, step_, p_ref_mw);
            m = link_.wait_next_state(name_, step_ + 1, seen);
        } while (m.step <= step_);
        step_ = m.step;
        report_ = m.report;
        return report_;
    }
    link_.send_reference(name_, -1, p_ref_mw);
    GridServerMessage m;
    if (link_.latest_state(name_, &m)) {
        step_ = m.step;
        report_ = m.report;
    }
    return report_;
}

}  // namespace packetgrid::net
