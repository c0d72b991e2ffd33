// SPDX-License-Identifier: MIT
// The CLI's secret files (the hostile probe's finding 16): `devices add --tokens-out` over a
// file anyone may read leaves a new 0600 file, and a credential file or an operator's token
// file that others may read is refused with the reason, before anything starts.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

#include "test_support.hpp"

namespace packetgrid::net {
namespace {

namespace fs = std::filesystem;
using testing::run_capture;

const std::string kCli = testing::cli();

struct Folder {
    fs::path dir = testing::temp_dir("pg-credential-files");
    Folder() { fs::create_directories(dir); }
    ~Folder() { fs::remove_all(dir); }
};

unsigned mode_of(const fs::path& p) {
    struct stat st {};
    EXPECT_EQ(::stat(p.c_str(), &st), 0) << p;
    return st.st_mode & 07777;
}

void write_world_readable(const fs::path& p, const std::string& text) {
    {
        std::ofstream f(p);
        f << text;
    }
    fs::permissions(p, fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read |
                           fs::perms::others_read);
}

TEST(CredentialFilesCli, DevicesAddReplacesAReadableTokensFileWithANew0600One) {
    Folder f;
    const fs::path db = f.dir / "creds.db", tokens = f.dir / "device.tokens";
    write_world_readable(tokens, "an old file\n");
    int status = -1;
    const std::string log = run_capture(kCli + " devices add --db " + db.string() +
                                            " --vpp pem --ids 0-9 --tokens-out " + tokens.string(),
                                        &status);
    ASSERT_EQ(status, 0) << log;
    EXPECT_EQ(mode_of(tokens), 0600u);
    EXPECT_EQ(mode_of(db), 0600u);
    const std::string text = testing::slurp(tokens);
    EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 10) << text;
    EXPECT_EQ(text.rfind("0 ", 0), 0u) << text;
}

TEST(CredentialFilesCli, ACredentialFileOthersMayReadIsRefused) {
    Folder f;
    const fs::path db = f.dir / "creds.db";
    int status = -1;
    std::string log = run_capture(
        kCli + " operators add --db " + db.string() + " --name alice --role operator", &status);
    ASSERT_EQ(status, 0) << log;
    fs::permissions(db, fs::perms::group_read | fs::perms::others_read, fs::perm_options::add);
    log = run_capture(kCli + " operators list --db " + db.string(), &status);
    EXPECT_EQ(status, 1) << log;  // an I/O problem, as an unreadable file is
    EXPECT_NE(log.find(db.string() + ": the credential file has mode 0644"), std::string::npos)
        << log;
    EXPECT_EQ(log.find("alice"), std::string::npos) << log;
}

TEST(CredentialFilesCli, HilRefusesAnOperatorTokenFileOthersMayRead) {
    Folder f;
    const fs::path token = f.dir / "operator.token", out = f.dir / "out";
    write_world_readable(token, "op-token-a1b2c3d4e5f6\n");
    int status = -1;
    const std::string log =
        run_capture(kCli + " hil " + testing::scenario("paper-agc.toml") +
                        " --lockstep --set duration_s=240 --set vpp[1].devices[0].count=20"
                        " --set vpp[1].devices[1].count=2 --operator-token-file " +
                        token.string() + " --out " + out.string(),
                    &status);
    EXPECT_EQ(status, 1) << log;
    EXPECT_NE(log.find(token.string() + ": --operator-token-file has mode 0644"), std::string::npos)
        << log;
    EXPECT_FALSE(fs::exists(out / "summary.json"));
}

}  // namespace
}  // namespace packetgrid::net
