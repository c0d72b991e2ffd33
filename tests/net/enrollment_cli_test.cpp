// SPDX-License-Identifier: MIT
// `packetgrid devices add --kind --rating-kw --capacity-kwh`: a device enrolled as what it is
// may claim that or less at its hello, and a server reading the credential file refuses a
// hello claiming more (a hostile probe's finding: ten enrolled ids said hello as 10,000 kW
// batteries and the VPP reported 100 MW). Bad enrollment arguments are refused, naming what.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "net_test_support.hpp"
#include "packetgrid/net/vpp_server.hpp"
#include "test_support.hpp"

namespace packetgrid::net {
namespace {

namespace fs = std::filesystem;
using ::packetgrid::testing::run_capture;

const std::string kCli = ::packetgrid::testing::cli();

std::map<std::uint32_t, std::string> read_tokens(const fs::path& file) {
    std::map<std::uint32_t, std::string> out;
    std::ifstream in(file);
    std::uint32_t id = 0;
    std::string token;
    while (in >> id >> token) out[id] = token;
    return out;
}

TEST(EnrollmentCli, AHelloClaimingMoreThanTheEnrollmentIsRefusedByTheServer) {
    const fs::path dir = ::packetgrid::testing::temp_dir("pg-enroll");
    fs::create_directories(dir);
    const fs::path db = dir / "credentials.db", tokens = dir / "tokens";
    int status = -1;
    run_capture(kCli + " devices add --db " + db.string() +
                    " --ids 0-9 --kind battery --rating-kw 5 --capacity-kwh 13.5 --tokens-out " +
                    tokens.string() + " 2>&1",
                &status);
    ASSERT_EQ(status, 0);
    const std::string list = run_capture(kCli + " devices list --db " + db.string(), &status);
    EXPECT_NE(list.find("pem 3 active"), std::string::npos) << list;
    EXPECT_NE(list.find("battery 5 kW 13.5 kWh"), std::string::npos) << list;
    const auto token = read_tokens(tokens);
    ASSERT_EQ(token.size(), 10u);

    VppServerOptions o;
    o.port = 0;
    o.credential_file = db;
    VppServer server(o);
    server.start();
    // Each on a connection of its own: a refused hello before any is admitted closes it.
    auto hello = [&](const Hello& h) { return testing::DeviceClient(server.port()).ask({h}); };
    const Hello huge{3, DeviceKind::kBattery, 10000.0, 13.5 * 3.6e6, "", token.at(3)};
    EXPECT_EQ(testing::error_of(hello(huge)), ErrorCode::kImplausibleRegistration);
    const Hello tank{4, DeviceKind::kWaterHeater, 4.5, 0.0, "", token.at(4)};
    EXPECT_EQ(testing::error_of(hello(tank)), ErrorCode::kImplausibleRegistration);
    const Hello as_enrolled{3, DeviceKind::kBattery, 5.0, 13.5 * 3.6e6, "", token.at(3)};
    const auto reply = hello(as_enrolled);
    ASSERT_EQ(reply.size(), 1u);
    EXPECT_TRUE(std::holds_alternative<Welcome>(reply.front()));
    server.stop();
    fs::remove_all(dir);
}

TEST(EnrollmentCli, RefusesBadEnrollmentArgumentsNamingWhat) {
    const fs::path dir = ::packetgrid::testing::temp_dir("pg-enroll-bad");
    fs::create_directories(dir);
    const std::string add = kCli + " devices add --db " + (dir / "c.db").string() + " --ids 0-1 ";
    for (const auto& [args, says] : std::vector<std::pair<std::string, std::string>>{
             {"--kind toaster --rating-kw 1 --capacity-kwh 0", "--kind 'toaster'"},
             {"--kind battery --rating-kw 0 --capacity-kwh 1", "--rating-kw"},
             {"--kind battery --rating-kw 5", "--capacity-kwh"},
             {"--rating-kw 5", "need --kind"}}) {
        int status = 0;
        const std::string out = run_capture(add + args + " 2>&1", &status);
        EXPECT_NE(status, 0) << args;
        EXPECT_NE(out.find(says), std::string::npos) << args << ": " << out;
    }
    fs::remove_all(dir);
}

}  // namespace
}  // namespace packetgrid::net
