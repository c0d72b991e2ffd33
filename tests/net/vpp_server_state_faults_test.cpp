// SPDX-License-Identifier: MIT
// The durable state's failures, through the real `packetgrid vpp-server --state`: a state
// that cannot be written, or whose file is deleted under the server, makes it exit non-zero
// (after /readyz has said so); a file another server holds, an empty one or one holding a
// value no device could have sent is refused at start. Each fails loudly rather than serving
// on with a ledger that is not kept (docs/security.md, "Durable state").
#include <gtest/gtest.h>
#include <signal.h>

#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "child_process.hpp"
#include "packetgrid/net/detail/state_store.hpp"
#include "packetgrid/net/ws_client.hpp"
#include "test_support.hpp"

namespace packetgrid::net {
namespace {

namespace fs = std::filesystem;
using packetgrid::testing::ChildProcess;

// `vpp-server --state FILE` on a port it picks, its log beside the file; `prefix` goes
// before the command (a shell that limits it).
std::unique_ptr<ChildProcess> start_server(const fs::path& state,
                                           const std::string& log_name,
                                           const std::string& speed = "10",
                                           std::vector<std::string> prefix = {}) {
    std::vector<std::string> argv = std::move(prefix);
    for (const std::string& a :
         {packetgrid::testing::cli(), std::string("vpp-server"), std::string("--port"),
          std::string("0"), std::string("--state"), state.string(), std::string("--speed"), speed})
        argv.push_back(a);
    return std::make_unique<ChildProcess>(argv, state.parent_path() / log_name);
}

HttpResponse get(std::uint16_t port, const std::string& target) {
    HttpRequest r;
    r.port = port;
    r.target = target;
    return http_request(r);
}

fs::path fresh_dir(const std::string& name) {
    const fs::path dir = packetgrid::testing::temp_dir(name);
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

// Finding 5: a full disk. The server's files may grow to 64 KiB (RLIMIT_FSIZE, with SIGXFSZ
// ignored so that a write past it fails with EFBIG as on a full disk): enough to start, and
// the WAL outgrows it within a few periods of counters.
TEST(VppServerStateFaults, AServerWhoseStateCannotBeWrittenExitsNonZero) {
    const fs::path dir = fresh_dir("pg-state-full");
    const auto server =
        start_server(dir / "state.db", "server.log", "10",
                     {"/bin/sh", "-c", "trap '' XFSZ; exec prlimit --fsize=65536 \"$0\" \"$@\""});
    ASSERT_GT(server->await_listening_port(), 0) << server->log();
    EXPECT_EQ(server->await_exit(), 1) << server->log();
    const std::string log = server->log();
    EXPECT_NE(log.find("the state cannot be written"), std::string::npos) << log;
    fs::remove_all(dir);
}

// Finding 5 and 17: the file deleted under a running server. /readyz says so at once while
// /healthz (liveness) stays true, and the next write (here the one of SIGTERM's stop; at
// speed 0.01 no period comes first) fails the server, which exits non-zero.
TEST(VppServerStateFaults, AStateFileDeletedUnderTheServerMakesItUnreadyThenExitNonZero) {
    const fs::path dir = fresh_dir("pg-state-deleted");
    const auto server = start_server(dir / "state.db", "server.log", "0.01");
    const std::uint16_t port = server->await_listening_port();
    ASSERT_GT(port, 0) << server->log();
    const HttpResponse ready = get(port, "/readyz");
    EXPECT_EQ(ready.status, 200);
    EXPECT_EQ(nlohmann::json::parse(ready.body)["ready"], true);
    fs::remove(dir / "state.db");
    const HttpResponse unready = get(port, "/readyz");
    EXPECT_EQ(unready.status, 503);
    const auto j = nlohmann::json::parse(unready.body);
    EXPECT_EQ(j["ready"], false);
    EXPECT_EQ(j["why"], "the state file was deleted");
    EXPECT_EQ(get(port, "/healthz").status, 200);
    server->signal(SIGTERM);
    EXPECT_EQ(server->await_exit(), 1) << server->log();
    EXPECT_NE(server->log().find("the state file was deleted"), std::string::npos) << server->log();
    fs::remove_all(dir);
}

// Finding 10: two servers on one state file would overwrite each other's sequence marks.
TEST(VppServerStateFaults, ASecondServerOnTheSameStateFileRefusesToStart) {
    const fs::path dir = fresh_dir("pg-state-shared");
    const auto first = start_server(dir / "state.db", "first.log");
    const std::uint16_t port = first->await_listening_port();
    ASSERT_GT(port, 0) << first->log();
    const auto second = start_server(dir / "state.db", "second.log");
    EXPECT_EQ(second->await_exit(), 1) << second->log();
    EXPECT_NE(second->log().find("in use by another server"), std::string::npos) << second->log();
    EXPECT_EQ(get(port, "/readyz").status, 200);  // the first one serves on, undisturbed
    fs::remove_all(dir);
}

// Finding 17: an empty file is no fresh start, and a stored value is checked as live input.
TEST(VppServerStateFaults, AnEmptyOrOutOfBoundsStateIsRefusedAtStart) {
    const fs::path dir = fresh_dir("pg-state-refused");
    std::ofstream(dir / "empty.db").close();
    const auto empty = start_server(dir / "empty.db", "empty.log");
    EXPECT_EQ(empty->await_exit(), 1) << empty->log();
    EXPECT_NE(empty->log().find("empty (0 bytes)"), std::string::npos) << empty->log();
    {
        detail::StateStore store(dir / "bad.db");
        DurableHub hub;
        hub.p_ref_mw = 0.5;
        store.write({{"pem", hub}}, detail::TimeBase{1.7e9, 1.0}, 1.7e9);
        detail::SqliteDb raw(dir / "bad.db");
        raw.exec("UPDATE hubs SET p_ref_mw = 1e999");
    }
    const auto bad = start_server(dir / "bad.db", "bad.log");
    EXPECT_EQ(bad->await_exit(), 1) << bad->log();
    EXPECT_NE(bad->log().find("VPP 'pem': p_ref_mw = inf is not in [-100000, 100000]"),
              std::string::npos)
        << bad->log();
    fs::remove_all(dir);
}

}  // namespace
}  // namespace packetgrid::net
