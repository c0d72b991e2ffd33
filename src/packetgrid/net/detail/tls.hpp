// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: TLS over Asio and Beast (OpenSSL 3, Debian libssl-dev), for the
// server's https/wss and for our clients.

#include <filesystem>
#include <string>

#include "packetgrid/net/detail/asio.hpp"
// clang-format off
#include <boost/asio/ssl.hpp>
#include <boost/beast/ssl.hpp>
// clang-format on

namespace packetgrid::net {
namespace ssl = boost::asio::ssl;
}  // namespace packetgrid::net

namespace packetgrid::net::detail {

/// A server context from a PEM certificate chain and key, TLS 1.2 and later; throws
/// core::IoError naming the file that cannot be used.
ssl::context server_tls_context(const std::filesystem::path& cert,
                                const std::filesystem::path& key);
/// A client context that verifies the server against the CA certificates in `ca_file`
/// (empty: the system's), TLS 1.2 and later; throws core::IoError.
ssl::context client_tls_context(const std::filesystem::path& ca_file);
/// Sets SNI and host-name verification of `host` on a client stream's SSL handle.
bool set_server_name(SSL* ssl, const std::string& host);

}  // namespace packetgrid::net::detail
