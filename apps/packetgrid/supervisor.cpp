// SPDX-License-Identifier: MIT
#include "supervisor.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <fstream>
#include <thread>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/credentials.hpp"

extern char** environ;

namespace fs = std::filesystem;
namespace pg = packetgrid;

fs::path make_private_dir(const std::string& prefix) {
    std::string templ = (fs::temp_directory_path() / (prefix + "-XXXXXX")).string();
    if (mkdtemp(templ.data()) == nullptr)
        throw pg::core::IoError(
            fmt::format("cannot make a private folder {}: {}", templ, std::strerror(errno)));
    return templ;
}

Supervisor::Supervisor(fs::path logs) : logs_(std::move(logs)) {}

Supervisor::~Supervisor() {
    stop_all();
}

namespace {

// The inherited environment without hil's own secrets and without what the child is given
// (getenv takes the first of two entries of one name), plus the child's.
std::vector<std::string> child_environment(const std::vector<std::string>& extra) {
    std::vector<std::string> env;
    for (char** e = environ; *e != nullptr; ++e) {
        const std::string entry = *e;
        bool secret = false;
        for (const auto& [role, name] : pg::net::kTokenVariables)
            secret = secret || entry.rfind(std::string(name) + "=", 0) == 0;
        for (const std::string& x : extra)
            if (const auto eq = x.find('='); eq != std::string::npos)
                secret = secret || entry.rfind(x.substr(0, eq + 1), 0) == 0;
        if (!secret) env.push_back(entry);
    }
    env.insert(env.end(), extra.begin(), extra.end());
    return env;
}

}  // namespace

void Supervisor::spawn(Child& c) {
    const std::string log = (logs_ / (c.name + ".log")).string();
    // Built before fork: the child only calls async-signal-safe functions.
    std::vector<std::string> env = child_environment(c.env);
    std::vector<char*> argv, envp;
    for (auto& s : c.args) argv.push_back(s.data());
    argv.push_back(nullptr);
    for (auto& s : env) envp.push_back(s.data());
    envp.push_back(nullptr);
    const pid_t pid = fork();
    if (pid < 0) throw pg::core::IoError("hil: fork failed");
    if (pid == 0) {
        prctl(PR_SET_PDEATHSIG, SIGTERM);  // the child dies with hil, whatever kills hil
        const int fd =
            open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_NOFOLLOW | O_CLOEXEC, 0600);
        if (fd >= 0) {
            dup2(fd, STDOUT_FILENO);
            dup2(fd, STDERR_FILENO);
        }
        execve(argv[0], argv.data(), envp.data());
        _exit(127);
    }
    c.pid = pid;
    c.status = 0;
    c.running = true;
    ++c.starts;
}

Child& Supervisor::start(const std::string& name,
                         const std::vector<std::string>& args,
                         const std::vector<std::string>& env) {
    children_.push_back({name, args, env});
    spawn(children_.back());
    return children_.back();
}

void Supervisor::restart(Child& c) {
    if (!c.running) spawn(c);
}

Child* Supervisor::poll() {
    for (auto& c : children_) {
        if (!c.running) continue;
        if (waitpid(c.pid, &c.status, WNOHANG) == c.pid) {
            c.running = false;
            return &c;
        }
    }
    return nullptr;
}

bool Supervisor::wait_for(Child& c, double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (c.running && std::chrono::steady_clock::now() < end) {
        poll();
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return !c.running;
}

void Supervisor::stop(Child& c) {
    if (!c.running) return;
    kill(c.pid, SIGTERM);
    if (!wait_for(c, 5.0)) {
        kill(c.pid, SIGKILL);
        waitpid(c.pid, &c.status, 0);
        c.running = false;
    }
}

void Supervisor::stop_all() {
    for (auto it = children_.rbegin(); it != children_.rend(); ++it) stop(*it);
}

std::string Supervisor::log_of(const Child& c) const {
    std::ifstream in(logs_ / (c.name + ".log"));
    std::string text((std::istreambuf_iterator<char>(in)), {});
    return text.size() > 2000 ? text.substr(text.size() - 2000) : text;
}

std::string describe(const Child& c) {
    if (WIFEXITED(c.status))
        return fmt::format("{} exited with status {}", c.name, WEXITSTATUS(c.status));
    if (WIFSIGNALED(c.status))
        return fmt::format("{} was killed by signal {}", c.name, WTERMSIG(c.status));
    return c.name + " stopped";
}

bool crashed(const Child& c) {
    return !c.running && WIFSIGNALED(c.status);
}

void run_tool(Supervisor& sup, const std::string& name, const std::vector<std::string>& args) {
    Child& c = sup.start(name, args);
    sup.wait_for(c, 60.0);
    if (c.running || !WIFEXITED(c.status) || WEXITSTATUS(c.status) != 0) {
        sup.stop(c);
        throw pg::core::IoError(
            fmt::format("hil: {} failed ({}):\n{}", name, describe(c), sup.log_of(c)));
    }
}

void wait_ready(Supervisor& sup,
                const std::atomic<bool>& stop,
                const std::string& what,
                double timeout_s,
                const std::function<bool()>& ready) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (!ready()) {
        if (stop) throw pg::core::Interrupted("hil: interrupted");
        if (Child* c = sup.poll())
            throw pg::core::IoError(fmt::format("hil: {} while waiting for {}:\n{}", describe(*c),
                                                what, sup.log_of(*c)));
        if (std::chrono::steady_clock::now() > end)
            throw pg::core::IoError(fmt::format("hil: {} not ready within {} s", what, timeout_s));
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
}
