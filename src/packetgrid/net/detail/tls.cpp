// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/tls.hpp"

#include <fmt/format.h>
#include <openssl/ssl.h>
#include <openssl/x509v3.h>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::net::detail {

namespace {
// TLS 1.2's suites restricted to forward secrecy (ECDHE) and AEAD ciphers (AES-GCM,
// ChaCha20-Poly1305): OpenSSL's default list still offers the CBC suites with SHA-1 MACs
// (the hostile probe's finding), whose padding has broken before (Lucky 13) and whose
// static-RSA variants give no forward secrecy. TLS 1.3's suites are all AEAD already.
constexpr const char* kTls12Ciphers =
    "ECDHE-ECDSA-AES128-GCM-SHA256:ECDHE-RSA-AES128-GCM-SHA256:"
    "ECDHE-ECDSA-AES256-GCM-SHA384:ECDHE-RSA-AES256-GCM-SHA384:"
    "ECDHE-ECDSA-CHACHA20-POLY1305:ECDHE-RSA-CHACHA20-POLY1305";

void harden(ssl::context& ctx) {
    ctx.set_options(ssl::context::default_workarounds | ssl::context::no_sslv2 |
                    ssl::context::no_sslv3 | ssl::context::no_tlsv1 | ssl::context::no_tlsv1_1 |
                    ssl::context::single_dh_use);
    if (SSL_CTX_set_cipher_list(ctx.native_handle(), kTls12Ciphers) != 1)
        throw core::IoError("TLS: OpenSSL has none of the AEAD suites with forward secrecy");
}
}  // namespace

ssl::context server_tls_context(const std::filesystem::path& cert,
                                const std::filesystem::path& key) {
    ssl::context ctx(ssl::context::tls_server);
    harden(ctx);
    boost::system::error_code ec;
    ctx.use_certificate_chain_file(cert.string(), ec);
    if (ec)
        throw core::IoError(
            fmt::format("{}: not a usable certificate chain: {}", cert.string(), ec.message()));
    ctx.use_private_key_file(key.string(), ssl::context::pem, ec);
    if (ec)
        throw core::IoError(
            fmt::format("{}: not a usable private key: {}", key.string(), ec.message()));
    if (SSL_CTX_check_private_key(ctx.native_handle()) != 1)
        throw core::IoError(fmt::format("{}: the key does not match the certificate {}",
                                        key.string(), cert.string()));
    return ctx;
}

ssl::context client_tls_context(const std::filesystem::path& ca_file) {
    ssl::context ctx(ssl::context::tls_client);
    harden(ctx);
    boost::system::error_code ec;
    if (ca_file.empty())
        ctx.set_default_verify_paths(ec);
    else
        ctx.load_verify_file(ca_file.string(), ec);
    if (ec)
        throw core::IoError(
            fmt::format("{}: not a usable CA file: {}", ca_file.string(), ec.message()));
    ctx.set_verify_mode(ssl::verify_peer);
    return ctx;
}

bool set_server_name(SSL* ssl, const std::string& host) {
    // SNI for a name (not for an IP address, which TLS forbids), and the check that the
    // certificate names this host, as a DNS name or an IP address.
    boost::system::error_code ec;
    boost::asio::ip::make_address(host, ec);
    const bool ip_ok = !ec;
    if (!ip_ok && !SSL_set_tlsext_host_name(ssl, host.c_str())) return false;
    X509_VERIFY_PARAM* param = SSL_get0_param(ssl);
    X509_VERIFY_PARAM_set_hostflags(param, X509_CHECK_FLAG_NO_PARTIAL_WILDCARDS);
    return ip_ok ? X509_VERIFY_PARAM_set1_ip_asc(param, host.c_str()) == 1
                 : X509_VERIFY_PARAM_set1_host(param, host.c_str(), 0) == 1;
}

}  // namespace packetgrid::net::detail
