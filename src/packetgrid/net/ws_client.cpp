// SPDX-License-Identifier: MIT
#include "packetgrid/net/ws_client.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <variant>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/detail/asio.hpp"
#include "packetgrid/net/detail/connector.hpp"

namespace packetgrid::net {

namespace {

using detail::seconds;

// Runs the context until `done` or the timeout; a pending operation is then cancelled and
// its handler run, so the stream is left in a known state.
bool run_until(asio::io_context& ioc, const bool& done, double timeout_s, tcp::socket& socket) {
    ioc.restart();
    const auto deadline = std::chrono::steady_clock::now() + seconds(timeout_s);
    while (!done && std::chrono::steady_clock::now() < deadline) ioc.run_one_until(deadline);
    if (done) return true;
    beast::error_code ec;
    socket.cancel(ec);
    ioc.restart();
    while (ioc.run_one() > 0) {
    }
    return false;
}

using PlainWs = websocket::stream<beast::tcp_stream>;
using TlsWs = websocket::stream<detail::TlsTcpStream>;
}  // namespace

struct WsClient::Impl {
    asio::io_context ioc{1};
    std::optional<ssl::context> tls;
    std::variant<std::monostate, PlainWs, TlsWs> ws;
    beast::flat_buffer buffer;
    std::string where;
    bool open = false;
    std::vector<std::pair<std::string, std::string>> handshake_headers;
    tcp::socket& socket() {
        if (auto* p = std::get_if<PlainWs>(&ws)) return beast::get_lowest_layer(*p).socket();
        return beast::get_lowest_layer(std::get<TlsWs>(ws)).socket();
    }
    // Runs one asynchronous operation on the stream to its end or the timeout.
    template <typename Start>
    beast::error_code run(const char* what, double timeout_s, Start start) {
        bool done = false;
        beast::error_code result;
        std::visit(
            [&](auto& s) {
                if constexpr (!std::is_same_v<std::decay_t<decltype(s)>, std::monostate>)
                    start(s, [&](beast::error_code e, auto&&...) {
                        result = e;
                        done = true;
                    });
            },
            ws);
        if (!run_until(ioc, done, timeout_s, socket())) {
            open = false;
            throw core::IoError(fmt::format("{}: {} timed out", where, what));
        }
        return result;
    }
};

WsClient::WsClient() : impl_(std::make_unique<Impl>()) {}
WsClient::~WsClient() {
    if (impl_ && impl_->open) close();
}
WsClient::WsClient(WsClient&&) noexcept = default;
WsClient& WsClient::operator=(WsClient&&) noexcept = default;

void WsClient::connect(const std::string& host,
                       std::uint16_t port,
                       const std::string& target,
                       double timeout_s) {
    Endpoint e;
    e.host = host;
    e.port = port;
    connect(e, target, timeout_s);
}

void WsClient::set_handshake_headers(std::vector<std::pair<std::string, std::string>> headers) {
    impl_->handshake_headers = std::move(headers);
}

void WsClient::connect(const Endpoint& server, const std::string& target, double timeout_s) {
    auto& im = *impl_;
    im.where = server.url() + target;
    if (server.tls) {
        im.tls.emplace(detail::client_tls_context(server.ca_file));
        im.ws.emplace<TlsWs>(im.ioc, *im.tls);
    } else {
        im.ws.emplace<PlainWs>(im.ioc);
    }
    bool done = false;
    detail::ConnectOutcome outcome;
    std::visit(
        [&](auto& s) {
            if constexpr (!std::is_same_v<std::decay_t<decltype(s)>, std::monostate>)
                detail::async_connect(s.next_layer(), server, timeout_s,
                                      [&](const detail::ConnectOutcome& o) {
                                          outcome = o;
                                          done = true;
                                      });
        },
        im.ws);
    // Each stage has its own timeout (the connector's); this one is a safety net.
    if (!run_until(im.ioc, done, 3.0 * timeout_s, im.socket()))
        throw core::IoError(fmt::format("{}: connect timed out", im.where));
    if (!outcome) throw core::IoError(fmt::format("{}: {}", im.where, outcome.message()));
    // A client masks what it sends in this buffer and writes it a buffer at a time: Beast's
    // 4 KB default made a batch frame of 2,000 statuses (600 KB) 150 system calls.
    std::visit(
        [](auto& s) {
            if constexpr (!std::is_same_v<std::decay_t<decltype(s)>, std::monostate>)
                s.write_buffer_bytes(std::size_t{1} << 18);
        },
        im.ws);
    std::visit(
        [&](auto& s) {
            if constexpr (!std::is_same_v<std::decay_t<decltype(s)>, std::monostate>)
                s.set_option(websocket::stream_base::decorator(
                    [h = im.handshake_headers](websocket::request_type& req) {
                        for (const auto& [name, value] : h) req.set(name, value);
                    }));
        },
        im.ws);
    const beast::error_code result = im.run("handshake", timeout_s, [&](auto& s, auto h) {
        s.async_handshake(fmt::format("{}:{}", server.host, server.port), target, h);
    });
    if (result)
        throw core::IoError(fmt::format("{}: handshake failed: {}", im.where, result.message()));
    std::visit(
        [](auto& s) {
            if constexpr (!std::is_same_v<std::decay_t<decltype(s)>, std::monostate>) s.text(true);
        },
        im.ws);
    im.open = true;
}

void WsClient::send(const std::string& text, double timeout_s) {
    auto& im = *impl_;
    if (std::holds_alternative<std::monostate>(im.ws))
        throw core::IoError("ws client: send before connect");
    const beast::error_code result =
        im.run("send", timeout_s, [&](auto& s, auto h) { s.async_write(asio::buffer(text), h); });
    if (result) {
        im.open = false;
        throw core::IoError(fmt::format("{}: send failed: {}", im.where, result.message()));
    }
}

std::optional<std::string> WsClient::receive(double timeout_s) {
    auto& im = *impl_;
    if (std::holds_alternative<std::monostate>(im.ws))
        throw core::IoError("ws client: receive before connect");
    beast::error_code result;
    try {
        result = im.run("receive", timeout_s, [&](auto& s, auto h) { s.async_read(im.buffer, h); });
    } catch (const core::IoError&) {
        // A cancelled read leaves a Beast stream unusable: the connection is given up.
        im.open = false;
        return std::nullopt;
    }
    if (result) {
        im.open = false;
        throw core::IoError(fmt::format("{}: connection closed: {}", im.where, result.message()));
    }
    std::string text = beast::buffers_to_string(im.buffer.data());
    im.buffer.consume(im.buffer.size());
    return text;
}

void WsClient::close() {
    auto& im = *impl_;
    if (!im.open) return;
    im.open = false;
    try {
        im.run("close", 1.0,
               [&](auto& s, auto h) { s.async_close(websocket::close_code::normal, h); });
    } catch (const core::IoError&) {
    }
    beast::error_code ec;
    im.socket().close(ec);
}

bool WsClient::is_open() const {
    return impl_->open;
}

int WsClient::close_code() const {
    const auto& ws = impl_->ws;
    if (const auto* p = std::get_if<PlainWs>(&ws)) return static_cast<int>(p->reason().code);
    if (const auto* t = std::get_if<TlsWs>(&ws)) return static_cast<int>(t->reason().code);
    return 0;
}

namespace {

// One request over `stream` (plain or TLS), each step bounded by the timeout.
// One request over `stream` (plain or TLS) to `server`, each stage bounded by the timeout;
// `stage` names the one that failed.
template <class Stream>
beast::error_code exchange(asio::io_context& ioc,
                           Stream& stream,
                           const Endpoint& server,
                           http::request<http::string_body>& req,
                           http::response<http::string_body>& res,
                           double timeout_s,
                           std::string* stage) {
    beast::error_code ec;
    beast::flat_buffer buffer;
    auto& tcp = beast::get_lowest_layer(stream);
    detail::async_connect(stream, server, timeout_s, [&](const detail::ConnectOutcome& c) {
        if (!c) {
            ec = c.ec;
            *stage = c.stage;
            return;
        }
        *stage = "send failed";
        tcp.expires_after(seconds(timeout_s));
        http::async_write(stream, req, [&](beast::error_code we, std::size_t) {
            if ((ec = we)) return;
            *stage = "no response";
            tcp.expires_after(seconds(timeout_s));
            http::async_read(stream, buffer, res,
                             [&](beast::error_code re, std::size_t) { ec = re; });
        });
    });
    ioc.run();
    return ec;
}

}  // namespace

std::string HttpResponse::header(std::string_view name) const {
    const auto same = [](std::string_view a, std::string_view b) {
        return a.size() == b.size() &&
               std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
                   return std::tolower(static_cast<unsigned char>(x)) ==
                          std::tolower(static_cast<unsigned char>(y));
               });
    };
    for (const auto& [n, v] : headers)
        if (same(n, name)) return v;
    return {};
}

HttpResponse http_request(const HttpRequest& r) {
    const Endpoint server{r.host, r.port, r.tls, r.ca_file};
    const std::string where = server.url("http") + r.target;
    http::request<http::string_body> req(http::string_to_verb(r.method), r.target, 11);
    req.set(http::field::host, r.host);
    req.set(http::field::content_type, "application/json");
    if (!r.bearer_token.empty()) req.set(http::field::authorization, "Bearer " + r.bearer_token);
    for (const auto& [name, value] : r.headers) req.set(name, value);
    req.body() = r.body;
    req.prepare_payload();
    // Asynchronous operations, because only those honour the stream's timeout.
    asio::io_context ioc;
    http::response<http::string_body> res;
    std::string stage;
    beast::error_code ec;
    if (r.tls) {
        ssl::context ctx = detail::client_tls_context(r.ca_file);
        detail::TlsTcpStream stream(ioc, ctx);
        ec = exchange(ioc, stream, server, req, res, r.timeout_s, &stage);
    } else {
        beast::tcp_stream stream(ioc);
        ec = exchange(ioc, stream, server, req, res, r.timeout_s, &stage);
    }
    if (ec) {
        const std::string reason = ec == beast::error::timeout ? "timed out" : ec.message();
        throw core::IoError(fmt::format("{}: {}: {}", where, stage, reason));
    }
    HttpResponse out{static_cast<int>(res.result_int()), res.body(), {}};
    for (const auto& f : res)
        out.headers.emplace_back(std::string(f.name_string()), std::string(f.value()));
    return out;
}

}  // namespace packetgrid::net
