// SPDX-License-Identifier: MIT
// vpp_load: a load generator for `packetgrid vpp-server` on loopback (docs/benchmarks.md). Bounded
// in connections and time.
//
//   vpp_load --port P --mode batched --connections 2 --devices 20000 --seconds 10
//     K connections, each registering its share of the devices and keeping `--window`
//     batch frames of requests in flight: device requests decided per second.
//   vpp_load --port P --mode per-device --connections 1000 --rate 10000 --seconds 10
//     one device per connection, requests paced to a total of `--rate` per second (0: each
//     connection sends its next request when the last is answered): achieved rate and
//     request-to-decision latency percentiles.
//
// `--tls-ca FILE` speaks wss to a server started with --tls-cert (verifying its certificate
// against FILE and `--host`); `--tokens FILE` presents each device's own credential ('id
// token' lines, as `packetgrid devices add --tokens-out` writes them) to a server with --db.
//
// One network thread drives every connection (Beast, asynchronous), so the generator's
// own cost is small next to the server's; both share the machine's cores.
#include <fmt/format.h>
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <deque>
#include <fstream>
#include <memory>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <type_traits>
#include <unordered_map>
#include <vector>

// A client of the server's public protocol, so Beast directly (the net module keeps its own
// Asio header private). <utility> first: Boost 1.74's Asio uses std::exchange without
// including it, which fails under C++20.
// clang-format off
#include <utility>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
// clang-format on

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/percentile.hpp"
#include "packetgrid/net/credentials.hpp"
#include "packetgrid/net/detail/connector.hpp"
#include "packetgrid/net/protocol.hpp"

// GCC 12 reports Hello::kind "maybe uninitialized" inside std::variant's copy when vectors
// of messages are sliced below (a known false positive of -Wmaybe-uninitialized with
// variants at -O3); every field has a default member initializer.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

namespace pn = packetgrid::net;
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = boost::beast::websocket;
using tcp = boost::asio::ip::tcp;
using asio::steady_timer;
using clock_type = std::chrono::steady_clock;

namespace {

struct Config {
    std::string host = "127.0.0.1";
    std::uint16_t port = 8750;
    std::string mode = "per-device";
    int connections = 1000;
    int devices = 20000;
    double rate = 10000.0;
    double seconds = 10.0;
    int window = 4;
    std::string tls_ca;  // empty: plaintext ws
    std::unordered_map<std::uint32_t, std::string> tokens;
};

using PlainWs = websocket::stream<beast::tcp_stream>;
using TlsWs = websocket::stream<beast::ssl_stream<beast::tcp_stream>>;

struct Totals {
    std::int64_t sent = 0, decided = 0, errors = 0, failed_connections = 0;
    std::vector<double> latency_ms;
};

template <class Ws>
class Session : public std::enable_shared_from_this<Session<Ws>> {
  public:
    Session(asio::io_context& ioc,
            std::optional<packetgrid::net::ssl::context>& tls,
            const Config& c,
            Totals& t,
            std::uint32_t first_device,
            std::uint32_t devices,
            double interval_s,
            clock_type::time_point start,
            clock_type::time_point end)
        : ioc_(ioc),
          c_(c),
          t_(t),
          ws_(make_stream(ioc, tls)),
          timer_(ioc),
          first_(first_device),
          devices_(devices),
          interval_s_(interval_s),
          start_(start),
          end_(end) {
        // Above any number a server kept from an earlier run (as the emulator does).
        seq_ = static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                              std::chrono::system_clock::now().time_since_epoch())
                                              .count());
    }

    void run() {
        packetgrid::net::Endpoint server;
        server.host = c_.host;
        server.port = c_.port;
        server.tls = std::is_same_v<Ws, TlsWs>;
        packetgrid::net::detail::async_connect(
            ws_.next_layer(), server, 10.0,
            [self = this->shared_from_this()](const packetgrid::net::detail::ConnectOutcome& o) {
                if (!o) return self->fail();
                self->upgrade();
            });
    }

  private:
    static Ws make_stream(asio::io_context& ioc,
                          std::optional<packetgrid::net::ssl::context>& tls) {
        if constexpr (std::is_same_v<Ws, TlsWs>)
            return Ws(ioc, *tls);
        else
            return Ws(ioc);
    }
    void upgrade() {
        ws_.async_handshake(c_.host, "/ws/device", [self = this->shared_from_this()](auto h) {
            if (h) return self->fail();
            self->ws_.text(true);
            self->hello();
        });
    }
    bool batched() const { return c_.mode == "batched"; }
    void hello() {
        std::vector<pn::DeviceMessage> hellos;
        for (std::uint32_t d = 0; d < devices_; ++d) {
            pn::Hello h;
            h.device = first_ + d;
            h.kind = pn::DeviceKind::kWaterHeater;
            h.rating_kw = 4.5;
            if (const auto it = c_.tokens.find(h.device); it != c_.tokens.end())
                h.token = it->second;
            hellos.emplace_back(h);
        }
        // Hello frames of at most 2,000, each answered by one frame.
        for (std::size_t i = 0; i < hellos.size(); i += 2000) {
            std::vector<pn::DeviceMessage> chunk(
                hellos.begin() + static_cast<std::ptrdiff_t>(i),
                hellos.begin() + static_cast<std::ptrdiff_t>(std::min(hellos.size(), i + 2000)));
            enqueue(pn::encode_device_frame(chunk, batched()));
            ++hello_frames_;
        }
        read();
    }
    void start_load() {
        if (batched()) {
            for (int w = 0; w < c_.window; ++w) send_batch();
        } else if (interval_s_ > 0.0) {
            // A random phase, so that the connections' sends do not line up.
            std::mt19937_64 rng(first_);
            next_ = start_ +
                    std::chrono::duration_cast<clock_type::duration>(std::chrono::duration<double>(
                        std::uniform_real_distribution<double>(0, interval_s_)(rng)));
            schedule();
        } else {
            send_one();
        }
    }
    void schedule() {
        if (next_ >= end_) return;
        timer_.expires_at(next_);
        timer_.async_wait([self = this->shared_from_this()](auto e) {
            if (e) return;
            self->send_one();
            self->next_ += std::chrono::duration_cast<clock_type::duration>(
                std::chrono::duration<double>(self->interval_s_));
            self->schedule();
        });
    }
    void send_one() {
        if (clock_type::now() >= end_) return;
        sent_at_.push_back(clock_type::now());
        ++t_.sent;
        enqueue(pn::encode_device_frame({pn::Request{first_, ++seq_, pn::PacketMode::kCharge, 0.5}},
                                        false));
    }
    void send_batch() {
        if (clock_type::now() >= end_) return;
        std::vector<pn::DeviceMessage> reqs;
        for (int i = 0; i < 2000; ++i) {
            reqs.push_back(pn::Request{first_ + cursor_, ++seq_, pn::PacketMode::kCharge, 0.5});
            cursor_ = (cursor_ + 1) % devices_;
        }
        sent_at_.push_back(clock_type::now());
        t_.sent += 2000;
        enqueue(pn::encode_device_frame(reqs, true));
    }
    void read() {
        ws_.async_read(buffer_, [self = this->shared_from_this()](auto e, std::size_t) {
            if (e) return;  // closed at the end, or broken (counted by the server)
            self->on_reply();
            self->read();
        });
    }
    void on_reply() {
        const std::string text = beast::buffers_to_string(buffer_.data());
        buffer_.consume(buffer_.size());
        if (hello_frames_ > 0) {
            if (--hello_frames_ == 0) start_load();
            return;
        }
        std::vector<pn::ServerMessage> m;
        std::string why;
        if (!pn::parse_server_frame(text, m, &why)) {
            ++t_.errors;
            return;
        }
        const auto now = clock_type::now();
        if (!sent_at_.empty()) {
            if (now < end_)
                t_.latency_ms.push_back(
                    std::chrono::duration<double, std::milli>(now - sent_at_.front()).count());
            sent_at_.pop_front();
        }
        for (const auto& x : m) {
            if (std::holds_alternative<pn::Grant>(x) || std::holds_alternative<pn::Deny>(x))
                ++t_.decided;
            else if (std::holds_alternative<pn::ProtocolError>(x))
                ++t_.errors;
        }
        if (batched())
            send_batch();
        else if (interval_s_ <= 0.0)
            send_one();
    }
    void enqueue(std::string frame) {
        queue_.push_back(std::move(frame));
        if (!writing_) write();
    }
    void write() {
        writing_ = true;
        ws_.async_write(asio::buffer(queue_.front()),
                        [self = this->shared_from_this()](auto e, std::size_t) {
                            self->writing_ = false;
                            if (e) return self->fail();
                            self->queue_.pop_front();
                            if (!self->queue_.empty()) self->write();
                        });
    }
    void fail() {
        if (failed_) return;
        failed_ = true;
        ++t_.failed_connections;
    }

    asio::io_context& ioc_;
    const Config& c_;
    Totals& t_;
    Ws ws_;
    steady_timer timer_;
    beast::flat_buffer buffer_;
    std::deque<std::string> queue_;
    std::deque<clock_type::time_point> sent_at_;
    bool writing_ = false, failed_ = false;
    std::uint32_t first_, devices_, cursor_ = 0;
    std::uint64_t seq_ = 0;
    int hello_frames_ = 0;
    double interval_s_;
    clock_type::time_point start_, end_, next_;
};

// 'id token' lines (packetgrid devices add --tokens-out), read as the emulator reads them (a
// secret file: this user's, mode 0600); exits naming the file or a bad line.
std::unordered_map<std::uint32_t, std::string> read_tokens(const std::string& path) {
    try {
        return packetgrid::net::read_token_file(path);
    } catch (const packetgrid::core::IoError& e) {
        fmt::print(stderr, "error: {}\n", e.what());
        std::exit(2);
    }
}

}  // namespace

int main(int argc, char** argv) {
    Config c;
    CLI::App app("Load generator for packetgrid vpp-server (loopback)");
    app.add_option("--host", c.host);
    app.add_option("--port", c.port);
    app.add_option("--mode", c.mode, "batched | per-device")
        ->check(CLI::IsMember({"batched", "per-device"}));
    app.add_option("--connections", c.connections)->check(CLI::Range(1, 10000));
    app.add_option("--devices", c.devices, "batched: devices in all")
        ->check(CLI::Range(1, 1000000));
    app.add_option("--rate", c.rate, "per-device: total requests/s, 0 = closed loop")
        ->check(CLI::Range(0.0, 1e6));
    app.add_option("--seconds", c.seconds)->check(CLI::Range(1.0, 120.0));
    app.add_option("--window", c.window, "batched: frames in flight per connection")
        ->check(CLI::Range(1, 64));
    std::string tokens_file;
    app.add_option("--tls-ca", c.tls_ca, "CA certificate: speak wss, verifying the server")
        ->check(CLI::ExistingFile);
    app.add_option("--tokens", tokens_file, "'id token' lines: each device's credential")
        ->check(CLI::ExistingFile);
    CLI11_PARSE(app, argc, argv);
    if (!tokens_file.empty()) c.tokens = read_tokens(tokens_file);
    std::optional<packetgrid::net::ssl::context> tls;
    if (!c.tls_ca.empty()) tls.emplace(packetgrid::net::detail::client_tls_context(c.tls_ca));
    // Thousands of sockets: lift the soft open-file limit to the hard one.
    rlimit lim{};
    if (getrlimit(RLIMIT_NOFILE, &lim) == 0) {
        lim.rlim_cur = lim.rlim_max;
        setrlimit(RLIMIT_NOFILE, &lim);
    }
    asio::io_context ioc{1};
    Totals t;
    const bool batched = c.mode == "batched";
    const int devices = batched ? c.devices : c.connections;
    // Connections are set up first (a second's head start), then the clock runs.
    const auto start = clock_type::now() + std::chrono::seconds(batched ? 1 : 2);
    const auto end = start + std::chrono::duration_cast<clock_type::duration>(
                                 std::chrono::duration<double>(c.seconds));
    const double interval_s =
        !batched && c.rate > 0.0 ? static_cast<double>(c.connections) / c.rate : 0.0;
    for (int k = 0; k < c.connections; ++k) {
        const auto first = static_cast<std::uint32_t>(std::int64_t{devices} * k / c.connections);
        const auto last =
            static_cast<std::uint32_t>(std::int64_t{devices} * (k + 1) / c.connections);
        if (tls)
            std::make_shared<Session<TlsWs>>(ioc, tls, c, t, first, last - first, interval_s, start,
                                             end)
                ->run();
        else
            std::make_shared<Session<PlainWs>>(ioc, tls, c, t, first, last - first, interval_s,
                                               start, end)
                ->run();
    }
    ioc.run_until(end + std::chrono::milliseconds(500));
    const double measured_s = c.seconds;
    fmt::print(
        "{{\"mode\": \"{}\", \"connections\": {}, \"devices\": {}, \"target_rate\": {}, "
        "\"seconds\": {}, \"sent\": {}, \"decided\": {}, \"decided_per_s\": {:.0f}, "
        "\"errors\": {}, \"failed_connections\": {}, \"latency_p50_ms\": {:.3f}, "
        "\"latency_p99_ms\": {:.3f}, \"latency_p999_ms\": {:.3f}}}\n",
        c.mode, c.connections, devices, batched ? 0.0 : c.rate, c.seconds, t.sent, t.decided,
        static_cast<double>(t.decided) / measured_s, t.errors, t.failed_connections,
        packetgrid::core::percentile(t.latency_ms, 0.5),
        packetgrid::core::percentile(t.latency_ms, 0.99),
        packetgrid::core::percentile(t.latency_ms, 0.999));
    return t.failed_connections > 0 ? 1 : 0;
}
