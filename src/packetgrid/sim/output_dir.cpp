// SPDX-License-Identifier: MIT
#include "packetgrid/sim/output_dir.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/file.h>
#include <unistd.h>

#include <cmath>
#include <fstream>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::sim {

namespace fs = std::filesystem;

namespace {

// ".NAME.tmp" as stage() names it, for the kinds of file a run stages (tables, JSON, the
// resolved scenario, figures) and the folder's write probe: what a killed run leaves.
bool is_stray_staged_file(const std::string& name) {
    if (name.size() <= 5 || name.front() != '.' || !name.ends_with(".tmp")) return false;
    const std::string staged = name.substr(1, name.size() - 5);
    for (const char* ext : {".csv", ".json", ".toml", ".png"})
        if (staged.ends_with(ext)) return true;
    return staged == "write-test";
}

// The folder held by this run: two runs into one folder would rename each other's files into
// place half-written, and a staged file of a run still going is not a stray.
int take_folder(const fs::path& dir) {
    const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) throw core::IoError(dir.string() + ": cannot open the output folder");
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
        ::close(fd);
        throw core::IoError(dir.string() +
                            ": another run is writing into this output folder (one at a time)");
    }
    return fd;
}

// A run killed with SIGKILL (or a power cut) renames nothing into place and removes nothing:
// its staged files are the next run's to remove.
void remove_stray_staged_files(const fs::path& dir) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec))
        if (e.is_regular_file(ec) && is_stray_staged_file(e.path().filename().string()))
            fs::remove(e.path(), ec);
}

}  // namespace

OutputDir::OutputDir(fs::path dir) : dir_(std::move(dir)) {
    std::error_code ec;
    // The folders this creates, innermost first: removed again if nothing is committed.
    for (fs::path p = fs::absolute(dir_, ec); !p.empty() && !fs::exists(p, ec);
         p = p.parent_path()) {
        created_.push_back(p);
        if (p == p.parent_path()) break;
    }
    fs::create_directories(dir_, ec);
    if (ec || !fs::is_directory(dir_))
        throw core::IoError(dir_.string() + ": cannot create the output folder (" + ec.message() +
                            ")");
    lock_fd_ = take_folder(dir_);
    const fs::path probe = dir_ / ".write-test.tmp";
    {
        std::ofstream out(probe);
        if (!out) {
            ::close(lock_fd_);
            throw core::IoError(dir_.string() + ": the output folder is not writable");
        }
    }
    fs::remove(probe, ec);
    remove_stray_staged_files(dir_);
}

OutputDir::~OutputDir() {
    if (!committed_) {
        std::error_code ec;
        for (const auto& name : staged_) fs::remove(dir_ / ("." + name + ".tmp"), ec);
        // fs::remove leaves a folder that is not empty (someone else's files) in place.
        for (const auto& p : created_) fs::remove(p, ec);
    }
    if (lock_fd_ >= 0) ::close(lock_fd_);
}

fs::path OutputDir::stage(const std::string& name) {
    staged_.push_back(name);
    return dir_ / ("." + name + ".tmp");
}

void OutputDir::write_text(const std::string& name, const std::string& text) {
    const fs::path p = stage(name);
    std::ofstream out(p, std::ios::binary);
    out << text;
    if (!out.flush()) throw core::IoError(p.string() + ": write failed");
}

namespace {

// The path ("vpp.pem.soc_min") of the first number in `j` that is not finite; "" if none.
std::string first_non_finite(const nlohmann::ordered_json& j, const std::string& at) {
    if (j.is_number_float() && !std::isfinite(j.get<double>())) return at.empty() ? "(top)" : at;
    if (j.is_object()) {
        for (const auto& [key, v] : j.items()) {
            const std::string found = first_non_finite(v, at.empty() ? key : at + "." + key);
            if (!found.empty()) return found;
        }
    } else if (j.is_array()) {
        for (std::size_t i = 0; i < j.size(); ++i) {
            const std::string found = first_non_finite(j[i], at + "[" + std::to_string(i) + "]");
            if (!found.empty()) return found;
        }
    }
    return {};
}

}  // namespace

void OutputDir::write_json(const std::string& name, const nlohmann::ordered_json& j) {
    const std::string bad = first_non_finite(j, "");
    if (!bad.empty())
        throw core::SolverError(fmt::format(
            "{}: {} is not a finite number: the values diverged; nothing was written", name, bad));
    write_text(name, j.dump(2) + "\n");
}

void OutputDir::commit() {
    for (const auto& name : staged_) {
        std::error_code ec;
        const fs::path from = dir_ / ("." + name + ".tmp");
        if (!fs::exists(from)) continue;
        fs::rename(from, dir_ / name, ec);
        if (ec)
            throw core::IoError((dir_ / name).string() +
                                ": cannot move into place: " + ec.message());
    }
    committed_ = true;
}

}  // namespace packetgrid::sim
