// SPDX-License-Identifier: MIT
#pragma once
// A blocking WebSocket client with a timeout on every operation: what the emulator, the
// bridge and the tests use to talk to the VPP server. Not thread-safe; one per thread.

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

namespace packetgrid::net {

class WsClient {
  public:
    WsClient();
    ~WsClient();
    WsClient(WsClient&&) noexcept;
    WsClient& operator=(WsClient&&) noexcept;

    /// Connects and completes the WebSocket handshake; throws core::IoError (naming the
    /// address and the reason) on failure or after `timeout_s`.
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

/// One HTTP/1.1 request (the operator API); returns the status code, the body in
/// `response_body`. Blocking, for loopback tools and tests: the timeout bounds nothing but
/// the kernel's own. Throws core::IoError if the server cannot be reached.
int http_request(const std::string& host,
                 std::uint16_t port,
                 const std::string& method,
                 const std::string& target,
                 const std::string& body,
                 const std::string& bearer_token,
                 std::string* response_body,
                 double timeout_s = 5.0);

}  // namespace packetgrid::net
