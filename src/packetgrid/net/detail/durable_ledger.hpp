// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the server's durable state at work (docs/security.md,
// "Durable state"). Replies that a batch of device frames earned wait here until the hubs'
// changes are committed to SQLite in one transaction, so a grant never leaves the server
// before it is in the ledger; sequence marks alone and the counters wait for a full write
// (each period, at stop) or one second, so that a batch of denies costs no transaction.
// Without a state file replies pass straight through.

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "packetgrid/net/detail/asio.hpp"
#include "packetgrid/net/detail/channel.hpp"
#include "packetgrid/net/detail/state_store.hpp"
#include "packetgrid/net/hub.hpp"

namespace packetgrid::net::detail {

/// A VPP whose devices the durable state keeps.
struct DurableVpp {
    std::string name;
    DeviceHub* hub;
};

class DurableLedger {
  public:
    /// `file` empty: no durable state. `fail` stops the server (a state it cannot write, or
    /// a file deleted or replaced under it): the replies held for the failed write never
    /// leave. Throws core::IoError if the file cannot be locked, is empty or cannot be written.
    DurableLedger(asio::io_context& ioc,
                  const std::filesystem::path& file,
                  std::vector<DurableVpp> vpps,
                  std::function<void(const std::string&)> fail);

    bool enabled() const { return store_ != nullptr; }
    /// Restores each VPP from the file, with server time 0 at `base`. Call once, before
    /// anything is served.
    void restore(const TimeBase& base);
    /// Sends `frame` to `s` (an empty frame closes it) once the state is written, if
    /// `durable` and there is a state; at once otherwise.
    void deliver(const std::shared_ptr<Session>& s,
                 std::string frame,
                 bool durable,
                 bool then_close);
    /// Writes what changed (one transaction) and sends the frames held for it. A
    /// registration or packet change is always written; sequence marks and counters with
    /// `full`, or when a second has passed since the last full write.
    void flush(bool full = false);

    bool restored() const { return restored_; }
    /// Empty while there is no state, or it is writable as far as can be seen without
    /// writing (StateFileLock::cannot_write) and no write has failed; otherwise why not, in
    /// words without the file's path (GET /readyz answers anyone).
    std::string not_writable() const;
    /// Wall-clock seconds between the last write of the restored state and this start.
    double downtime_s() const { return downtime_s_; }
    std::int64_t commits() const { return commits_; }

  private:
    struct Held {
        std::weak_ptr<Session> session;
        std::string frame;
        bool then_close;
    };
    asio::io_context& ioc_;
    std::unique_ptr<StateStore> store_;
    std::vector<DurableVpp> vpps_;
    std::function<void(const std::string&)> fail_;
    TimeBase base_;
    std::vector<Held> held_;
    bool flush_posted_ = false;
    double full_write_wall_s_ = 0.0;  // wall time of the last write with sequence marks
    std::string failed_;              // why the last write failed, if it did
    bool restored_ = false;
    double downtime_s_ = 0.0;
    std::int64_t commits_ = 0;
};

}  // namespace packetgrid::net::detail
