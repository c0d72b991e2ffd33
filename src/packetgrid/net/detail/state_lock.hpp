// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the durable state's file, held by one server at a time
// (docs/security.md, "Durable state"). Two servers on one file would overwrite each other's
// sequence marks, and a mark one of them lost lets a replayed message through after a
// restart; so the server holds an exclusive lock on the file (flock, which the kernel drops
// however the process ends, and which SQLite's own byte-range locks do not touch) and a
// second one refuses to start. An empty file is refused rather than taken for a fresh start
// (it is not a state any server wrote), and a file deleted or replaced under the running
// server is noticed: what it writes from then on would be lost at the next start.

#include <filesystem>
#include <string>

namespace packetgrid::net::detail {

class StateFileLock {
  public:
    /// Opens `file` (creating it, 0600, if there is none) and locks it. Throws core::IoError
    /// naming the file if another process holds it, or if it exists and is empty.
    explicit StateFileLock(const std::filesystem::path& file);
    ~StateFileLock();
    StateFileLock(const StateFileLock&) = delete;
    StateFileLock& operator=(const StateFileLock&) = delete;

    /// Empty while the path still names the file held; otherwise why not (deleted, replaced).
    std::string moved_away() const;
    /// Empty while the state looks writable: the file in place and its file system neither
    /// read-only nor full; otherwise why not (for /readyz: a write may still fail, and then
    /// the server stops).
    std::string cannot_write() const;

  private:
    std::filesystem::path file_;
    int fd_ = -1;
    bool created_ = false;  // there was no file before: a fresh start
};

}  // namespace packetgrid::net::detail
