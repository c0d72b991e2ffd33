// SPDX-License-Identifier: MIT
#pragma once
// `hil --tls`: a certificate authority made for one run, and a server certificate it signs
// for the loopback address, made with the openssl command.

#include <filesystem>

#include "supervisor.hpp"

struct ThrowawayTls {
    std::filesystem::path ca_cert;      ///< what the clients trust (--tls-ca)
    std::filesystem::path server_cert;  ///< --tls-cert (subjectAltName IP:127.0.0.1, localhost)
    std::filesystem::path server_key;   ///< --tls-key
};

/// Makes them in `dir` (a private folder); the CA's key is deleted once the server's
/// certificate is signed, so no other certificate can ever chain to it. Throws
/// core::IoError if openssl is missing or fails.
ThrowawayTls make_throwaway_tls(Supervisor& sup, const std::filesystem::path& dir);
