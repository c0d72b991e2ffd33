// SPDX-License-Identifier: MIT
#pragma once
// Where a client of ours connects: host, port, and whether over TLS (wss/https).

#include <cstdint>
#include <filesystem>
#include <string>

namespace packetgrid::net {

struct Endpoint {
    std::string host = "127.0.0.1";
    std::uint16_t port = 8750;
    bool tls = false;
    /// CA certificates (PEM) that the server's certificate must chain to; empty: the
    /// system's. The host name (or IP address) must be in the certificate.
    std::filesystem::path ca_file;

    /// "ws://" or "wss://" (or "http(s)://") host ":" port, the scheme naming TLS.
    std::string url(const char* plain_scheme = "ws") const;
};

/// Parses "wss://host:port", "ws://host:port", "https://...", "http://..." or "host:port"
/// (plaintext); a path after the port is not allowed. Throws core::ConfigError naming the
/// text and what is wrong.
Endpoint parse_endpoint(const std::string& text);

}  // namespace packetgrid::net
