// SPDX-License-Identifier: MIT
#pragma once
// The child processes of `packetgrid hil`: started with their own environment (secrets go
// there, never on a command line that every user of the host can read), logged to private
// files, reaped, restarted and stopped.

#include <sys/types.h>

#include <atomic>
#include <deque>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

struct Child {
    std::string name;
    std::vector<std::string> args;
    /// "NAME=value" entries added to the environment the child inherits (from which every
    /// PACKETGRID_*_TOKEN of hil's own is removed first).
    std::vector<std::string> env;
    pid_t pid = -1;
    int status = 0;
    bool running = false;
    int starts = 0;
};

/// A folder only this user can enter (mkdtemp, 0700) in the system's temp folder: hil's
/// logs, credential file and certificates. Throws core::IoError if it cannot be made.
std::filesystem::path make_private_dir(const std::string& prefix);

class Supervisor {
  public:
    /// Logs go to `logs`/<name>.log (0600, never through a symbolic link).
    explicit Supervisor(std::filesystem::path logs);
    ~Supervisor();  ///< stops every child
    Supervisor(const Supervisor&) = delete;
    Supervisor& operator=(const Supervisor&) = delete;

    Child& start(const std::string& name,
                 const std::vector<std::string>& args,
                 const std::vector<std::string>& env = {});
    /// Starts an exited child again with the same arguments and environment.
    void restart(Child& c);
    /// Reaps exited children; returns the first one that exited, if any.
    Child* poll();
    bool wait_for(Child& c, double timeout_s);
    /// SIGTERM, then SIGKILL after 5 s.
    void stop(Child& c);
    void stop_all();
    /// The last 2,000 bytes of a child's log.
    std::string log_of(const Child& c) const;

  private:
    void spawn(Child& c);
    std::filesystem::path logs_;
    std::deque<Child> children_;
};

/// "emulate exited with status 1", "vpp-server was killed by signal 9".
std::string describe(const Child& c);

/// Whether an exited child was killed by a signal (a crash, SIGKILL, the OOM killer), which
/// starting it again may mend, rather than exiting on its own: a server exits on its own, non-
/// zero, for what a restart would meet again (a state it cannot write, a state file another
/// server holds), and says why in its log.
bool crashed(const Child& c);

/// Runs a tool (openssl) to its end under `sup`; throws core::IoError with its log if it
/// fails.
void run_tool(Supervisor& sup, const std::string& name, const std::vector<std::string>& args);

/// Waits until `ready()` while every child runs; throws naming the child that died, or
/// core::Interrupted once `stop` is set.
void wait_ready(Supervisor& sup,
                const std::atomic<bool>& stop,
                const std::string& what,
                double timeout_s,
                const std::function<bool()>& ready);
