// SPDX-License-Identifier: MIT
#include "packetgrid/net/bridge.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <deque>
#include <memory>
#include <nlohmann/json.hpp>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"
#include "packetgrid/net/detail/asio.hpp"

namespace packetgrid::net {

bool BridgeOptions::is_valid(core::Refusal* why) const {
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
        if (v.is_number_float()) v = std::round(v.get<double>() / quantum_mw) * quantum_mw;
    };
    const std::string type = j.value("type", "");
    if (type == "reference" && j.contains("p_ref_mw")) {
        round(j["p_ref_mw"]);
    } else if (type == "vpp_state" && j.contains("report") && j["report"].is_object()) {
        for (const char* key : {"p_mw", "p_ref_mw", "p_total_mw", "p_base_mw", "e_mwh",
                                "e_capacity_mwh", "p_ch_max_mw", "p_dis_max_mw"})
            if (j["report"].contains(key)) round(j["report"][key]);
    } else {
        return text;
    }
    return j.dump();
}

namespace {

using Stream = websocket::stream<beast::tcp_stream>;

// One grid connection and its own connection to the server.
class Relay : public std::enable_shared_from_this<Relay> {
  public:
    Relay(asio::io_context& ioc, tcp::socket socket, const BridgeOptions& o, BridgeCounters& c)
        : ioc_(ioc), o_(o), counters_(c), down_(std::move(socket)), up_(ioc) {}

    void start() {
        ++counters_.connections;
        beast::get_lowest_layer(down_).expires_after(seconds(o_.timeout_s));
        down_.async_accept([self = shared_from_this()](beast::error_code ec) {
            if (ec) return self->fail(ec);
            beast::get_lowest_layer(self->down_).expires_never();
            self->connect_up();
        });
    }

  private:
    struct Side {
        Stream* ws;
        beast::flat_buffer buffer;
        std::deque<std::string> queue;
        bool writing = false;
    };
    static std::chrono::steady_clock::duration seconds(double s) {
        return std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double>(s));
    }
    void connect_up() {
        beast::error_code ec;
        const auto address = asio::ip::make_address(o_.server_host, ec);
        if (ec) return fail(ec);
        beast::get_lowest_layer(up_).expires_after(seconds(o_.timeout_s));
        beast::get_lowest_layer(up_).async_connect(
            tcp::endpoint(address, o_.server_port),
            [self = shared_from_this()](beast::error_code e) {
                if (e) return self->fail(e);
                self->up_.async_handshake(
                    fmt::format("{}:{}", self->o_.server_host, self->o_.server_port), "/ws/grid",
                    [self](beast::error_code h) {
                        if (h) return self->fail(h);
                        beast::get_lowest_layer(self->up_).expires_never();
                        self->read(self->grid_, self->server_, &BridgeCounters::to_server);
                        self->read(self->server_, self->grid_, &BridgeCounters::to_grid);
                    });
            });
    }
    void read(Side& from, Side& to, std::int64_t BridgeCounters::*count) {
        from.ws->async_read(from.buffer, [self = shared_from_this(), &from, &to, count](
                                             beast::error_code ec, std::size_t) {
            if (ec) return self->fail(ec);
            std::string text = quantize_grid_message(beast::buffers_to_string(from.buffer.data()),
                                                     self->o_.quantum_mw);
            from.buffer.consume(from.buffer.size());
            ++(self->counters_.*count);
            if (self->o_.latency_ms > 0.0) {
                // A constant delay keeps the order: timers of equal length expire in order.
                auto timer = std::make_shared<asio::steady_timer>(self->ioc_);
                timer->expires_after(seconds(self->o_.latency_ms * 1e-3));
                timer->async_wait(
                    [self, timer, &to, text = std::move(text)](beast::error_code) mutable {
                        self->enqueue(to, std::move(text));
                    });
            } else {
                self->enqueue(to, std::move(text));
            }
            self->read(from, to, count);
        });
    }
    void enqueue(Side& to, std::string text) {
        if (closed_) return;
        to.queue.push_back(std::move(text));
        if (!to.writing) write(to);
    }
    void write(Side& to) {
        to.writing = true;
        to.ws->text(true);
        to.ws->async_write(asio::buffer(to.queue.front()),
                           [self = shared_from_this(), &to](beast::error_code ec, std::size_t) {
                               to.writing = false;
                               if (ec) return self->fail(ec);
                               to.queue.pop_front();
                               if (!to.queue.empty()) self->write(to);
                           });
    }
    void fail(beast::error_code ec) {
        if (closed_) return;
        closed_ = true;
        if (ec != websocket::error::closed && ec != asio::error::eof &&
            ec != asio::error::operation_aborted)
            ++counters_.failures;
        beast::error_code ignored;
        beast::get_lowest_layer(down_).socket().close(ignored);
        beast::get_lowest_layer(up_).socket().close(ignored);
    }

    asio::io_context& ioc_;
    const BridgeOptions& o_;
    BridgeCounters& counters_;
    Stream down_, up_;
    Side grid_{&down_, {}, {}, false}, server_{&up_, {}, {}, false};
    bool closed_ = false;
};

void accept(asio::io_context& ioc,
            tcp::acceptor& acceptor,
            const BridgeOptions& o,
            BridgeCounters& c) {
    acceptor.async_accept([&](beast::error_code ec, tcp::socket socket) {
        if (ec == asio::error::operation_aborted) return;
        if (!ec) {
            socket.set_option(tcp::no_delay(true), ec);
            std::make_shared<Relay>(ioc, std::move(socket), o, c)->start();
        }
        accept(ioc, acceptor, o, c);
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
    accept(ioc, acceptor, o, counters);
    while (!stop) ioc.run_for(std::chrono::milliseconds(50));
    acceptor.close(ec);
    return counters;
}

}  // namespace packetgrid::net
