// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/state_lock.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::net::detail {

namespace {

// The existing file, or a new one (O_EXCL: two servers starting at once cannot both make it).
int open_state_file(const std::filesystem::path& file, bool* created) {
    constexpr int kFlags = O_RDWR | O_CLOEXEC | O_NOFOLLOW;
    int fd = ::open(file.c_str(), kFlags);
    if (fd < 0 && errno == ENOENT) {
        fd = ::open(file.c_str(), kFlags | O_CREAT | O_EXCL, 0600);
        *created = fd >= 0;
        if (fd < 0 && errno == EEXIST) fd = ::open(file.c_str(), kFlags);
    }
    if (fd < 0)
        throw core::IoError(
            fmt::format("{}: cannot open the state file: {}", file.string(), std::strerror(errno)));
    return fd;
}

}  // namespace

StateFileLock::StateFileLock(const std::filesystem::path& file) : file_(file) {
    fd_ = open_state_file(file, &created_);
    std::string why;
    struct stat st {};
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0)
        why = errno == EWOULDBLOCK
                  ? "it is in use by another server (two servers on one state file would "
                    "overwrite each other's sequence marks)"
                  : fmt::format("cannot lock it: {}", std::strerror(errno));
    else if (::fstat(fd_, &st) != 0)
        why = fmt::format("cannot read it: {}", std::strerror(errno));
    else if (!created_ && st.st_size == 0)
        why =
            "it is empty (0 bytes), which no server writes: it is not a state to start from; "
            "remove it to start afresh (its devices' sequence marks and packets are then "
            "forgotten)";
    if (!why.empty()) {
        ::close(fd_);
        throw core::IoError(fmt::format("{}: the state file: {}", file.string(), why));
    }
}

StateFileLock::~StateFileLock() {
    // After SQLite has closed its own descriptors (closing one of a file drops the process's
    // byte-range locks on it): the StateStore holds this lock longer than its database.
    if (fd_ >= 0) ::close(fd_);
}

std::string StateFileLock::moved_away() const {
    struct stat held {
    }, named{};
    if (::fstat(fd_, &held) != 0) return fmt::format("cannot be read: {}", std::strerror(errno));
    if (::stat(file_.c_str(), &named) != 0)
        return errno == ENOENT ? "was deleted"
                               : fmt::format("cannot be found: {}", std::strerror(errno));
    if (named.st_dev != held.st_dev || named.st_ino != held.st_ino)
        return "was replaced by another file";
    return {};
}

std::string StateFileLock::cannot_write() const {
    if (std::string why = moved_away(); !why.empty()) return "the state file " + why;
    struct statvfs fs {};
    if (::fstatvfs(fd_, &fs) != 0) return {};  // nothing known against it: the write decides
    if (fs.f_flag & ST_RDONLY) return "the state file's file system is read-only";
    if (fs.f_bavail == 0) return "the state file's file system is full";
    return {};
}

}  // namespace packetgrid::net::detail
