// SPDX-License-Identifier: MIT
#include "packetgrid/net/bridge.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <deque>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"
#include "packetgrid/net/detail/asio.hpp"
#include "packetgrid/net/detail/connector.hpp"
#include "packetgrid/pem/virtual_battery.hpp"

namespace packetgrid::net {

bool BridgeOptions::is_valid(core::Refusal* why) const {
    const std::uint16_t server_port = server.port;
    PG_CHECK_OPTION(why, server_port, server_port > 0);
    PG_CHECK_OPTION(why, latency_ms, latency_ms >= 0.0 && latency_ms <= 60000.0);
    PG_CHECK_OPTION(why, quantum_mw, quantum_mw >= 0.0 && quantum_mw <= 100.0);
    PG_CHECK_OPTION(why, timeout_s, timeout_s > 0.0 && timeout_s <= 600.0);
    return true;
}

std::string quantize_grid_message(const std::string& text, double quantum_mw) {
    if (quantum_mw <= 0.0) return text;
    auto j = nlohmann::json::parse(text, nullptr, false);
    if (j.is_discarded() || !j.is_object()) return text;
    auto round = [&](nlohmann::json& v) {
        if (!v.is_number_float()) return;
        // A value so large that its quantum count overflows passes unchanged: infinity would
        // serialize as null and turn a readable message into an unreadable one.
        const double rounded = std::round(v.get<double>() / quantum_mw) * quantum_mw;
        if (std::isfinite(rounded)) v = rounded;
    };
    // Any JSON may come from the grid side: a "type" that is not a string is passed on for
    // the server to refuse, never thrown from here (a throw would end the bridge).
    const auto type_it = j.find("type");
    if (type_it == j.end() || !type_it->is_string()) return text;
    const std::string& type = type_it->get_ref<const std::string&>();
    if (type == "reference" && j.contains("p_ref_mw")) {
        round(j["p_ref_mw"]);
    } else if (type == "vpp_state" && j.contains("report") && j["report"].is_object()) {
        // The report's powers and energies: its fields in MW and MWh.
        pem::VirtualBatteryReport::fields(
            [&](const char* key, auto, const pem::ReportFieldInfo& info) {
                const std::string_view unit = info.unit;
                if ((unit == "MW" || unit == "MWh") && j["report"].contains(key))
                    round(j["report"][key]);
            });
    } else {
        return text;
    }
    return j.dump();
}

namespace {

using DownStream = websocket::stream<beast::tcp_stream>;
using PlainUp = websocket::stream<beast::tcp_stream>;
using TlsUp = websocket::stream<beast::ssl_stream<beast::tcp_stream>>;

using detail::seconds;

// One grid connection and its own connection to the server (`Up`: plain or TLS).
template <class Up>
class Relay : public std::enable_shared_from_this<Relay<Up>> {
  public:
    Relay(asio::io_context& ioc,
          tcp::socket socket,
          const BridgeOptions& o,
          ssl::context* tls,
          BridgeCounters& c)
        : ioc_(ioc), o_(o), tls_(tls), counters_(c), down_(std::move(socket)), retry_(ioc) {}

    void start() {
        ++counters_.connections;
        beast::get_lowest_layer(down_).expires_after(seconds(o_.timeout_s));
        down_.async_accept([self = this->shared_from_this()](beast::error_code ec) {
            if (ec) return self->fail(ec);
            beast::get_lowest_layer(self->down_).expires_never();
            self->read_down();
            self->connect_up();
        });
    }

  private:
    struct Out {
        std::deque<std::string> queue;
        bool writing = false;
    };
    std::unique_ptr<Up> make_up() {
        if constexpr (std::is_same_v<Up, PlainUp>)
            return std::make_unique<Up>(ioc_);
        else
            return std::make_unique<Up>(ioc_, *tls_);
    }
    void connect_up() {
        up_ = make_up();
        up_ready_ = false;
        ++generation_;
        detail::async_connect(
            up_->next_layer(), o_.server, o_.timeout_s,
            [self = this->shared_from_this(), g = generation_](const detail::ConnectOutcome& c) {
                if (g != self->generation_) return;
                if (!c) return self->up_lost();
                self->handshake_up(g);
            });
    }
    void handshake_up(std::uint64_t g) {
        beast::get_lowest_layer(*up_).expires_after(seconds(o_.timeout_s));
        up_->async_handshake(fmt::format("{}:{}", o_.server.host, o_.server.port), "/ws/grid",
                             [self = this->shared_from_this(), g](beast::error_code h) {
                                 if (g != self->generation_) return;
                                 if (h) return self->up_lost();
                                 beast::get_lowest_layer(*self->up_).expires_never();
                                 self->up_->text(true);
                                 self->up_ready_ = true;
                                 self->backoff_s_ = 0.05;
                                 // A new server hears the grid's hello again, then what waited.
                                 if (!self->hello_.empty() && self->connected_before_) {
                                     self->up_out_.queue.push_front(self->hello_);
                                     ++self->counters_.reconnects;
                                 }
                                 self->connected_before_ = true;
                                 if (!self->up_out_.queue.empty()) self->write_up();
                                 self->read_up(g);
                             });
    }
    // The server went away: try again with backoff, keeping the grid's side open.
    void up_lost() {
        if (closed_) return;
        up_ready_ = false;
        up_out_.writing = false;
        ++generation_;
        retry_.expires_after(seconds(backoff_s_));
        backoff_s_ = std::min(2.0, 2.0 * backoff_s_);
        retry_.async_wait([self = this->shared_from_this()](beast::error_code ec) {
            if (!ec && !self->closed_) self->connect_up();
        });
    }
    void read_down() {
        down_.async_read(
            down_buffer_, [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                if (ec) return self->fail(ec);
                std::string text = quantize_grid_message(
                    beast::buffers_to_string(self->down_buffer_.data()), self->o_.quantum_mw);
                self->down_buffer_.consume(self->down_buffer_.size());
                if (self->hello_.empty()) self->hello_ = text;  // the grid's first word: its hello
                ++self->counters_.to_server;
                self->later([self, text = std::move(text)]() mutable {
                    // While the server is away the newest messages wait, the oldest are dropped.
                    if (self->up_out_.queue.size() >= 10000) self->up_out_.queue.pop_front();
                    self->up_out_.queue.push_back(std::move(text));
                    if (self->up_ready_ && !self->up_out_.writing) self->write_up();
                });
                self->read_down();
            });
    }
    void read_up(std::uint64_t g) {
        up_->async_read(
            up_buffer_, [self = this->shared_from_this(), g](beast::error_code ec, std::size_t) {
                if (g != self->generation_) return;
                if (ec) return self->up_lost();
                std::string text = quantize_grid_message(
                    beast::buffers_to_string(self->up_buffer_.data()), self->o_.quantum_mw);
                self->up_buffer_.consume(self->up_buffer_.size());
                ++self->counters_.to_grid;
                self->later([self, text = std::move(text)]() mutable {
                    self->down_out_.queue.push_back(std::move(text));
                    if (!self->down_out_.writing) self->write_down();
                });
                self->read_up(g);
            });
    }
    // Runs `f` after the bridge's latency (a constant delay keeps the order: timers of equal
    // length expire in order).
    template <typename F>
    void later(F f) {
        if (o_.latency_ms <= 0.0) return f();
        auto timer = std::make_shared<asio::steady_timer>(ioc_);
        timer->expires_after(seconds(o_.latency_ms * 1e-3));
        timer->async_wait([timer, f = std::move(f)](beast::error_code) mutable { f(); });
    }
    void write_down() {
        if (closed_) return;
        down_out_.writing = true;
        down_.text(true);
        down_.async_write(asio::buffer(down_out_.queue.front()),
                          [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                              self->down_out_.writing = false;
                              if (ec) return self->fail(ec);
                              self->down_out_.queue.pop_front();
                              if (!self->down_out_.queue.empty()) self->write_down();
                          });
    }
    void write_up() {
        up_out_.writing = true;
        up_->async_write(
            asio::buffer(up_out_.queue.front()),
            [self = this->shared_from_this(), g = generation_](beast::error_code ec, std::size_t) {
                if (g != self->generation_) return;
                self->up_out_.writing = false;
                if (ec) return self->up_lost();
                self->up_out_.queue.pop_front();
                if (!self->up_out_.queue.empty()) self->write_up();
            });
    }
    void fail(beast::error_code ec) {
        if (closed_) return;
        closed_ = true;
        // A connection to the server still being made (a name lookup has no socket to
        // close) is dropped when it completes, not handshaken and read from.
        ++generation_;
        if (ec != websocket::error::closed && ec != asio::error::eof &&
            ec != asio::error::operation_aborted)
            ++counters_.failures;
        beast::error_code ignored;
        retry_.cancel();
        beast::get_lowest_layer(down_).socket().close(ignored);
        if (up_) beast::get_lowest_layer(*up_).socket().close(ignored);
    }

    asio::io_context& ioc_;
    const BridgeOptions& o_;
    ssl::context* tls_;
    BridgeCounters& counters_;
    DownStream down_;
    std::unique_ptr<Up> up_;
    asio::steady_timer retry_;
    beast::flat_buffer down_buffer_, up_buffer_;
    Out down_out_, up_out_;
    std::string hello_;
    bool up_ready_ = false, connected_before_ = false, closed_ = false;
    std::uint64_t generation_ = 0;
    double backoff_s_ = 0.05;
};

void accept(asio::io_context& ioc,
            tcp::acceptor& acceptor,
            const BridgeOptions& o,
            ssl::context* tls,
            BridgeCounters& c) {
    acceptor.async_accept([&, tls](beast::error_code ec, tcp::socket socket) {
        if (ec == asio::error::operation_aborted) return;
        if (!ec) {
            socket.set_option(tcp::no_delay(true), ec);
            if (tls)
                std::make_shared<Relay<TlsUp>>(ioc, std::move(socket), o, tls, c)->start();
            else
                std::make_shared<Relay<PlainUp>>(ioc, std::move(socket), o, nullptr, c)->start();
        }
        accept(ioc, acceptor, o, tls, c);
    });
}

}  // namespace

BridgeCounters run_bridge(const BridgeOptions& o,
                          const std::atomic<bool>& stop,
                          void (*on_listening)(std::uint16_t port)) {
    core::require_valid(o, "bridge");
    asio::io_context ioc{1};
    tcp::acceptor acceptor(ioc);
    beast::error_code ec;
    const auto address = asio::ip::make_address(o.listen_address, ec);
    if (ec) throw core::ConfigError(fmt::format("bridge: bad address '{}'", o.listen_address));
    const tcp::endpoint ep(address, o.listen_port);
    acceptor.open(ep.protocol(), ec);
    if (!ec) acceptor.set_option(asio::socket_base::reuse_address(true), ec);
    if (!ec) acceptor.bind(ep, ec);
    if (!ec) acceptor.listen(asio::socket_base::max_listen_connections, ec);
    if (ec)
        throw core::IoError(fmt::format("bridge: cannot listen on {}:{}: {}", o.listen_address,
                                        o.listen_port, ec.message()));
    if (on_listening) on_listening(acceptor.local_endpoint().port());
    BridgeCounters counters;
    std::optional<ssl::context> tls;
    if (o.server.tls) tls.emplace(detail::client_tls_context(o.server.ca_file));
    accept(ioc, acceptor, o, tls ? &*tls : nullptr, counters);
    while (!stop) ioc.run_for(std::chrono::milliseconds(50));
    acceptor.close(ec);
    return counters;
}

}  // namespace packetgrid::net
