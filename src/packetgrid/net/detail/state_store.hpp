// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the VPP server's durable state in SQLite (docs/security.md,
// "Durable state"): per VPP the device registry with sequence high-water marks and the
// packet ledger, the reference and the counters. The server writes what changed in one
// transaction per period or per batch of messages, before the replies those messages earned
// leave (a grant a device received is always in the ledger); it reads everything back when
// it starts, and refuses a stored value that live input could not have carried.

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "packetgrid/net/detail/sqlite.hpp"
#include "packetgrid/net/detail/state_lock.hpp"
#include "packetgrid/net/durable_hub.hpp"

namespace packetgrid::net::detail {

/// Server time <-> wall-clock time: packets are stored by their wall-clock start and end,
/// so that a restarted server (whose clock starts again at 0) knows which have ended.
struct TimeBase {
    double t0_wall_s = 0.0;  ///< wall-clock seconds (Unix) at server time 0
    double speed = 1.0;      ///< server seconds per wall-clock second
    double to_wall(double t_s) const { return t0_wall_s + t_s / speed; }
    double to_server(double wall_s) const { return (wall_s - t0_wall_s) * speed; }
};

class StateStore {
  public:
    /// Locks `file` (StateFileLock), makes its tables and writes to it once, so that a state
    /// that cannot be written fails the start rather than the first grant. Throws
    /// core::IoError naming the file.
    explicit StateStore(const std::filesystem::path& file);

    struct Saved {
        std::map<std::string, DurableHub> hubs;  ///< by VPP name; times in server seconds
        double saved_at_wall_s = 0.0;            ///< the last write, 0 if none
    };
    /// Everything stored, with packet times on `base`. Throws core::IoError naming the file,
    /// the row and the value of anything outside the bounds of live input (a hello's, a
    /// sequence number's, a reference's; counters are never negative).
    Saved load(const TimeBase& base);
    /// One transaction: each VPP's changes (`DeviceHub::take_changes`).
    void write(const std::vector<std::pair<std::string, DurableHub>>& changes,
               const TimeBase& base,
               double now_wall_s);

    /// Empty while the file is still the one opened, in place; otherwise why not.
    std::string moved_away() const { return lock_.moved_away(); }
    /// StateFileLock::cannot_write.
    std::string cannot_write() const { return lock_.cannot_write(); }
    const std::filesystem::path& file() const { return file_; }

  private:
    std::filesystem::path file_;
    StateFileLock lock_;  // before the database: held until SQLite has closed the file
    SqliteDb db_;
    SqliteStatement put_device_, put_hub_;  // prepared once
};

}  // namespace packetgrid::net::detail
