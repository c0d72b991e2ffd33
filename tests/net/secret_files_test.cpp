// SPDX-License-Identifier: MIT
// Secret files (the hostile probe's finding 16): a token file or a credential file is read
// only when this user owns it and nobody else may read or replace it, and one written is a
// new file of mode 0600 whatever was there before.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/credentials.hpp"
#include "test_support.hpp"

namespace packetgrid::net {
namespace {

namespace fs = std::filesystem;

struct SecretDir {
    fs::path dir = packetgrid::testing::temp_dir("pg-secret-files");
    SecretDir() { fs::create_directories(dir); }
    ~SecretDir() { fs::remove_all(dir); }
};

unsigned mode_of(const fs::path& p) {
    struct stat st {};
    EXPECT_EQ(::lstat(p.c_str(), &st), 0) << p;
    return st.st_mode & 07777;
}

// The message of the IoError `f` throws, "" (and a failure) if it throws none.
template <class F>
std::string io_error_of(F&& f) {
    try {
        f();
    } catch (const core::IoError& e) {
        return e.what();
    }
    ADD_FAILURE() << "no IoError";
    return {};
}

const std::vector<std::pair<std::uint32_t, std::string>> kTokens = {{1, "aa"}, {2, "bb"}};

TEST(SecretFiles, ATokenFileThatGroupOrOthersMayReadIsRefused) {
    SecretDir d;
    const fs::path f = d.dir / "device.tokens";
    write_token_file(f, kTokens);
    EXPECT_EQ(read_token_file(f).at(2), "bb");
    for (unsigned mode : {0644u, 0640u, 0620u, 0604u}) {
        SCOPED_TRACE(mode);
        ASSERT_EQ(::chmod(f.c_str(), mode), 0);
        const std::string what = io_error_of([&] { read_token_file(f); });
        EXPECT_NE(what.find(f.string() + ": the token file has mode 0"), std::string::npos) << what;
        EXPECT_NE(what.find("chmod 600"), std::string::npos) << what;
    }
}

TEST(SecretFiles, ATokenFileAnotherUserOwnsIsRefused) {
    if (::geteuid() != 0) GTEST_SKIP() << "giving a file to another user takes root";
    SecretDir d;
    const fs::path f = d.dir / "device.tokens";
    write_token_file(f, kTokens);
    ASSERT_EQ(::chown(f.c_str(), 65534, 65534), 0);  // nobody's, still mode 0600
    const std::string what = io_error_of([&] { read_token_file(f); });
    EXPECT_NE(what.find("the token file is owned by user 65534"), std::string::npos) << what;
}

TEST(SecretFiles, ATokenFileReachedThroughASymbolicLinkOrNotAFileIsRefused) {
    SecretDir d;
    const fs::path f = d.dir / "device.tokens", link = d.dir / "link.tokens";
    write_token_file(f, kTokens);
    fs::create_symlink(f, link);
    EXPECT_NE(io_error_of([&] { read_token_file(link); }).find("is a symbolic link"),
              std::string::npos);
    EXPECT_NE(io_error_of([&] { read_token_file(d.dir); }).find("is not a regular file"),
              std::string::npos);
}

TEST(SecretFiles, WritingATokenFileReplacesAnOldOneWithANew0600File) {
    SecretDir d;
    const fs::path f = d.dir / "device.tokens";
    {
        std::ofstream old(f);
        old << "an old file anyone may read\n";
    }
    ASSERT_EQ(::chmod(f.c_str(), 0644), 0);
    write_token_file(f, kTokens);
    EXPECT_EQ(mode_of(f), 0600u);  // the old file's mode is not kept
    EXPECT_EQ(packetgrid::testing::slurp(f), "1 aa\n2 bb\n");
    EXPECT_EQ(read_token_file(f).size(), 2u);
    // Nothing else is left beside it (no temporary file).
    EXPECT_EQ(std::distance(fs::directory_iterator(d.dir), fs::directory_iterator()), 1);
}

TEST(SecretFiles, ACredentialFileIsMade0600AndRefusedWhenOthersMayReadIt) {
    SecretDir d;
    const fs::path db = d.dir / "credentials.db";
    { CredentialStore store(db); }
    EXPECT_EQ(mode_of(db), 0600u);
    { CredentialStore again(db); }  // its own file, as it was made: accepted
    ASSERT_EQ(::chmod(db.c_str(), 0644), 0);
    const std::string what = io_error_of([&] { CredentialStore store(db); });
    EXPECT_NE(what.find(db.string() + ": the credential file has mode 0644"), std::string::npos)
        << what;
}

}  // namespace
}  // namespace packetgrid::net
