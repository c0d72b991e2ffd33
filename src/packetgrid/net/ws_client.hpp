// SPDX-License-Identifier: MIT
#pragma once
// A blocking WebSocket client with a timeout on every operation, plain or over TLS: what the
// emulator and the tests use to talk to the VPP server. Not thread-safe; one per thread.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "packetgrid/net/endpoint.hpp"

namespace packetgrid::net {

class WsClient {
  public:
    WsClient();
    ~WsClient();
    WsClient(WsClient&&) noexcept;
    WsClient& operator=(WsClient&&) noexcept;

    /// Connects and completes the WebSocket handshake; throws core::IoError (naming the
    /// address and the reason) on failure or after `timeout_s`.
    void connect(const Endpoint& server, const std::string& target, double timeout_s);
    /// Header fields the next connect() adds to its handshake request (a browser's Cookie
    /// and Origin, say, in tests of the dashboard's stream).
    void set_handshake_headers(std::vector<std::pair<std::string, std::string>> headers);
    /// Plaintext to host:port.
    void connect(const std::string& host,
                 std::uint16_t port,
                 const std::string& target,
                 double timeout_s);
    /// Sends one text frame; throws core::IoError on failure or timeout.
    void send(const std::string& text, double timeout_s);
    /// The next frame, or nullopt after `timeout_s` with none; a timed-out read cannot be
    /// resumed, so the connection is then given up (is_open() false; reconnect).
    /// Throws core::IoError when the server closed the connection or it broke.
    std::optional<std::string> receive(double timeout_s);
    /// Closes politely (a close frame), ignoring errors.
    void close();
    bool is_open() const;
    /// The close code the server sent, 0 if none.
    int close_code() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// One HTTP/1.1 request to the operator API.
struct HttpRequest {
    std::string host = "127.0.0.1";
    std::uint16_t port = 8750;
    bool tls = false;               ///< https
    std::filesystem::path ca_file;  ///< with tls: the CA the server's certificate chains to
    std::string method = "GET";
    std::string target = "/api/state";
    std::string body;          ///< sent as application/json
    std::string bearer_token;  ///< sent as "Authorization: Bearer ..." unless empty
    /// More header fields, as given (Cookie, Origin).
    std::vector<std::pair<std::string, std::string>> headers;
    /// Connect, send and receive, each.
    double timeout_s = 5.0;
};
struct HttpResponse {
    int status = 0;
    std::string body;
    /// The header fields, names as sent.
    std::vector<std::pair<std::string, std::string>> headers;
    /// The value of header `name` (case-insensitive), empty if absent.
    std::string header(std::string_view name) const;
};

/// Sends `request` and reads the response. Blocking, for loopback tools and tests. Throws
/// core::IoError if the server cannot be reached or does not answer within the timeout.
HttpResponse http_request(const HttpRequest& request);

}  // namespace packetgrid::net
