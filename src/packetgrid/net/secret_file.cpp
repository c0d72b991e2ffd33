// SPDX-License-Identifier: MIT
#include "packetgrid/net/secret_file.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::net {

namespace {

[[noreturn]] void fail(const std::filesystem::path& file,
                       std::string_view what,
                       const std::string& why) {
    throw core::IoError(fmt::format("{}: {} {}", file.string(), what, why));
}

// The file descriptor of an existing secret file, checked on what was opened.
int open_checked(const std::filesystem::path& file, std::string_view what) {
    const int fd = ::open(file.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NONBLOCK);
    if (fd < 0)
        fail(file, what,
             errno == ELOOP ? std::string("is a symbolic link (give the file itself)")
                            : fmt::format("cannot be read ({})", std::strerror(errno)));
    struct stat st {};
    std::string why;
    if (::fstat(fd, &st) != 0)
        why = fmt::format("cannot be examined ({})", std::strerror(errno));
    else if (!S_ISREG(st.st_mode))
        why = "is not a regular file";
    else if (st.st_uid != ::geteuid())
        why = fmt::format(
            "is owned by user {}, not by this user ({}): another user may have put "
            "its own secrets there",
            st.st_uid, ::geteuid());
    else if ((st.st_mode & 077) != 0)
        why = fmt::format(
            "has mode {:04o}: group or others may read or replace it (chmod 600 it, and "
            "make new secrets if others could read it)",
            st.st_mode & 07777);
    if (!why.empty()) {
        ::close(fd);
        fail(file, what, why);
    }
    return fd;
}

bool write_all(int fd, std::string_view text) {
    while (!text.empty()) {
        const ssize_t n = ::write(fd, text.data(), text.size());
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return false;
        text.remove_prefix(static_cast<std::size_t>(n));
    }
    return true;
}

}  // namespace

void check_secret_file(const std::filesystem::path& file, std::string_view what) {
    ::close(open_checked(file, what));
}

std::string read_secret_file(const std::filesystem::path& file, std::string_view what) {
    const int fd = open_checked(file, what);
    std::string text;
    char buf[1 << 16];
    ssize_t n = 0;
    while ((n = ::read(fd, buf, sizeof buf)) != 0) {
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) {
            const int e = errno;
            ::close(fd);
            fail(file, what, fmt::format("cannot be read ({})", std::strerror(e)));
        }
        text.append(buf, static_cast<std::size_t>(n));
    }
    ::close(fd);
    return text;
}

void write_secret_file(const std::filesystem::path& file,
                       std::string_view text,
                       std::string_view what) {
    // A new file beside the old one (mkstemp makes it 0600 and never opens an existing
    // one), renamed over it: `devices add --tokens-out` into a 0644 file once kept that
    // mode, the hostile probe's finding 16.
    std::string temp = file.string() + ".XXXXXX";
    const int fd = ::mkstemp(temp.data());
    if (fd < 0) fail(file, what, fmt::format("cannot be created ({})", std::strerror(errno)));
    const bool written = ::fchmod(fd, 0600) == 0 && write_all(fd, text) && ::fsync(fd) == 0;
    const int e = errno;
    const bool closed = ::close(fd) == 0;
    if (!written || !closed || ::rename(temp.c_str(), file.c_str()) != 0) {
        const int why = written && closed ? errno : e;
        ::unlink(temp.c_str());
        fail(file, what, fmt::format("cannot be written ({})", std::strerror(why)));
    }
}

}  // namespace packetgrid::net
