// SPDX-License-Identifier: MIT
#pragma once
// A certificate authority made at test time with the openssl command, and server
// certificates it signs for the names a test asks for.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "test_support.hpp"

namespace packetgrid::net::testing {

struct TestCa {
    std::filesystem::path dir, cert, key;

    struct Issued {
        std::filesystem::path cert, key;
    };

    /// A new CA in `dir` (created).
    explicit TestCa(const std::filesystem::path& folder) : dir(folder) {
        std::filesystem::create_directories(dir);
        cert = dir / "ca.pem";
        key = dir / "ca.key";
        const int rc = packetgrid::testing::shell(
            "openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -keyout " +
            key.string() + " -out " + cert.string() +
            " -days 1 -subj /CN=packetgrid-test-ca -addext basicConstraints=critical,CA:TRUE"
            " -addext keyUsage=critical,keyCertSign,cRLSign");
        EXPECT_EQ(rc, 0) << "openssl could not make the test CA";
    }

    /// A server certificate named `name` for the subjectAltName `san` ("IP:127.0.0.1").
    Issued issue(const std::string& name, const std::string& san) const {
        Issued out{dir / (name + ".pem"), dir / (name + ".key")};
        const std::filesystem::path csr = dir / (name + ".csr"), ext = dir / (name + ".ext");
        {
            std::ofstream e(ext);
            e << "subjectAltName=" << san
              << "\nbasicConstraints=critical,CA:FALSE\nextendedKeyUsage=serverAuth\n";
        }
        const int a = packetgrid::testing::shell(
            "openssl req -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -keyout " +
            out.key.string() + " -out " + csr.string() + " -subj /CN=" + name);
        const int b = packetgrid::testing::shell("openssl x509 -req -in " + csr.string() + " -CA " +
                                                 cert.string() + " -CAkey " + key.string() +
                                                 " -CAcreateserial -days 1 -out " +
                                                 out.cert.string() + " -extfile " + ext.string());
        EXPECT_EQ(a | b, 0) << "openssl could not issue " << name;
        return out;
    }
};

}  // namespace packetgrid::net::testing
