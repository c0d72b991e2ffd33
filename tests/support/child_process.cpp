// SPDX-License-Identifier: MIT
#include "child_process.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <sstream>

#include "test_support.hpp"

namespace packetgrid::testing {

namespace fs = std::filesystem;

ChildProcess::ChildProcess(std::vector<std::string> argv,
                           fs::path log,
                           std::vector<std::string> env)
    : log_(std::move(log)) {
    std::ofstream(log_, std::ios::trunc).flush();
    pid_ = fork();
    if (pid_ == 0) {
        for (auto& e : env) putenv(e.data());
        if (!std::freopen(log_.c_str(), "a", stdout) || dup2(fileno(stdout), 2) < 0) _exit(126);
        std::vector<char*> args;
        for (auto& a : argv) args.push_back(a.data());
        args.push_back(nullptr);
        execv(args[0], args.data());
        _exit(127);
    }
}

ChildProcess::~ChildProcess() {
    if (!running()) return;
    if (stop_signal_ != SIGKILL) {
        kill(pid_, stop_signal_);
        if (eventually([&] { return !running(); }, stop_deadline_s_, 50)) return;
    }
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
}

std::string ChildProcess::log() const {
    return slurp(log_);
}

std::optional<std::vector<std::string>> ChildProcess::await_match(const std::string& pattern,
                                                                  double deadline_s) {
    const std::regex re(pattern);
    std::optional<std::vector<std::string>> found;
    eventually(
        [&] {
            // Read before asking whether it runs: a line written just before the exit counts.
            const bool alive = running();
            const std::string text = log();
            std::smatch m;
            if (std::regex_search(text, m, re)) {
                found = std::vector<std::string>(m.begin(), m.end());
                return true;
            }
            return !alive;
        },
        deadline_s, 50);
    return found;
}

std::uint16_t ChildProcess::await_listening_port(double deadline_s) {
    const auto m = await_match(R"(listening on [a-z]+://[^ ]*:(\d+))", deadline_s);
    return m ? static_cast<std::uint16_t>(std::stoi((*m)[1])) : 0;
}

bool ChildProcess::running() {
    if (status_ || pid_ <= 0) return false;
    int s = 0;
    if (waitpid(pid_, &s, WNOHANG) != pid_) return true;
    status_ = WIFEXITED(s) ? WEXITSTATUS(s) : 128 + WTERMSIG(s);
    return false;
}

void ChildProcess::signal(int sig) const {
    if (!status_ && pid_ > 0) kill(pid_, sig);
}

int ChildProcess::await_exit(double deadline_s) {
    if (!eventually([&] { return !running(); }, deadline_s, 50)) {
        kill(pid_, SIGKILL);
        waitpid(pid_, nullptr, 0);
        status_ = -1;
    }
    return *status_;
}

std::vector<pid_t> children_of(pid_t parent) {
    std::vector<pid_t> kids;
    const fs::path tasks = fs::path("/proc") / std::to_string(parent) / "task";
    std::error_code ec;
    for (const auto& task : fs::directory_iterator(tasks, ec)) {
        std::istringstream in(slurp(task.path() / "children"));
        for (pid_t k = 0; in >> k;) kids.push_back(k);
    }
    return kids;
}

std::vector<std::string> command_line_of(pid_t pid) {
    const std::string raw = slurp(fs::path("/proc") / std::to_string(pid) / "cmdline");
    std::vector<std::string> args;
    std::istringstream in(raw);
    for (std::string a; std::getline(in, a, '\0');) args.push_back(a);
    return args;
}

}  // namespace packetgrid::testing
