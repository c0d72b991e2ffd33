// SPDX-License-Identifier: MIT
#pragma once
// A process a test starts (the CLI, nats-server), its stdout and stderr in a log file that
// the test reads to learn what the process is doing: the port it listens on, the moment it
// is ready. Stopped and reaped when the object goes, so a failed assertion never leaves one
// behind: with SIGKILL (a crash), or first with the signal stop_with() names, for a process
// that stops children of its own on it (hil).

#include <sys/types.h>

#include <csignal>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "polling.hpp"

namespace packetgrid::testing {

class ChildProcess {
  public:
    /// Runs `argv` (argv[0] a path) with `env` ("NAME=value") added to this process's
    /// environment; its output goes to `log` (truncated first).
    ChildProcess(std::vector<std::string> argv,
                 std::filesystem::path log,
                 std::vector<std::string> env = {});
    ~ChildProcess();
    ChildProcess(const ChildProcess&) = delete;
    ChildProcess& operator=(const ChildProcess&) = delete;

    pid_t pid() const { return pid_; }
    const std::filesystem::path& log_file() const { return log_; }
    /// Everything the process has written so far.
    std::string log() const;
    /// The groups of the first match of `pattern` (ECMAScript) in the log, [0] the whole
    /// match, once it is there; nullopt if the process ended without writing it or the
    /// deadline passed.
    std::optional<std::vector<std::string>> await_match(const std::string& pattern,
                                                        double deadline_s = kHangDeadlineS);
    /// The port in the first "listening on ...:PORT" the process writes (vpp-server,
    /// aggregator, bridge); 0 if it never does.
    std::uint16_t await_listening_port(double deadline_s = kHangDeadlineS);
    /// True while the process has not exited (reaps it when it has).
    bool running();
    void signal(int sig) const;
    /// When the object goes: `sig` first, then SIGKILL if the process has not exited within
    /// `deadline_s`.
    void stop_with(int sig, double deadline_s = 30.0) {
        stop_signal_ = sig;
        stop_deadline_s_ = deadline_s;
    }
    /// Its exit status (128 + N if signal N ended it) once it exits; -1 if it is still
    /// running at the deadline, when it is killed.
    int await_exit(double deadline_s = kHangDeadlineS);

  private:
    std::filesystem::path log_;
    pid_t pid_ = -1;
    std::optional<int> status_;
    int stop_signal_ = SIGKILL;
    double stop_deadline_s_ = 0.0;
};

/// The pids of `parent`'s children.
std::vector<pid_t> children_of(pid_t parent);
/// A process's argv, from /proc (empty once it is gone).
std::vector<std::string> command_line_of(pid_t pid);

}  // namespace packetgrid::testing
