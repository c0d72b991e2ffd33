// SPDX-License-Identifier: MIT
#include "throwaway_tls.hpp"

#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "packetgrid/core/errors.hpp"

namespace fs = std::filesystem;

namespace {

std::string find_in_path(const std::string& tool) {
    const char* path = std::getenv("PATH");
    std::istringstream dirs(path != nullptr ? path : "/usr/bin:/bin");
    for (std::string d; std::getline(dirs, d, ':');) {
        const fs::path p = fs::path(d) / tool;
        if (!d.empty() && access(p.c_str(), X_OK) == 0) return p.string();
    }
    throw packetgrid::core::IoError(
        "hil --tls: the openssl command is not installed (apt-get "
        "install openssl)");
}

}  // namespace

ThrowawayTls make_throwaway_tls(Supervisor& sup, const fs::path& dir) {
    const std::string openssl = find_in_path("openssl");
    const fs::path ca_key = dir / "ca.key", csr = dir / "server.csr", ext = dir / "server.ext";
    ThrowawayTls t{dir / "ca.pem", dir / "server.pem", dir / "server.key"};
    // EC P-256 keys: quick to make, and what TLS 1.3 prefers.
    run_tool(sup, "openssl-ca",
             {openssl,
              "req",
              "-x509",
              "-newkey",
              "ec",
              "-pkeyopt",
              "ec_paramgen_curve:P-256",
              "-nodes",
              "-keyout",
              ca_key.string(),
              "-out",
              t.ca_cert.string(),
              "-days",
              "2",
              "-subj",
              "/CN=packetgrid hil throwaway CA",
              "-addext",
              "basicConstraints=critical,CA:TRUE",
              "-addext",
              "keyUsage=critical,keyCertSign,cRLSign"});
    run_tool(sup, "openssl-csr",
             {openssl, "req", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes",
              "-keyout", t.server_key.string(), "-out", csr.string(), "-subj", "/CN=127.0.0.1"});
    {
        std::ofstream e(ext);
        e << "subjectAltName=IP:127.0.0.1,DNS:localhost\n"
             "basicConstraints=critical,CA:FALSE\n"
             "keyUsage=critical,digitalSignature\n"
             "extendedKeyUsage=serverAuth\n";
        if (!e) throw packetgrid::core::IoError("hil --tls: cannot write " + ext.string());
    }
    run_tool(sup, "openssl-sign",
             {openssl, "x509", "-req", "-in", csr.string(), "-CA", t.ca_cert.string(), "-CAkey",
              ca_key.string(), "-CAcreateserial", "-out", t.server_cert.string(), "-days", "2",
              "-extfile", ext.string()});
    std::error_code ec;
    fs::remove(ca_key, ec);
    fs::remove(csr, ec);
    return t;
}
