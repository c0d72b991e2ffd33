// SPDX-License-Identifier: MIT
#include "packetgrid/sim/output_dir.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::sim {

namespace fs = std::filesystem;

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
    const fs::path probe = dir_ / ".write-test.tmp";
    {
        std::ofstream out(probe);
        if (!out) throw core::IoError(dir_.string() + ": the output folder is not writable");
    }
    fs::remove(probe, ec);
}

OutputDir::~OutputDir() {
    if (committed_) return;
    std::error_code ec;
    for (const auto& name : staged_) fs::remove(dir_ / ("." + name + ".tmp"), ec);
    // fs::remove leaves a folder that is not empty (someone else's files) in place.
    for (const auto& p : created_) fs::remove(p, ec);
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
