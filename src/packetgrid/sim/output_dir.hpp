// SPDX-License-Identifier: MIT
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace packetgrid::sim {

/// A run's output folder, written all or nothing: files are written under temporary names
/// and renamed into place by commit(); an exception before commit() removes them, so a
/// failed run leaves no half-written result (and the previous run's files stay intact), nor
/// an empty folder it created. A run holds the folder (an exclusive lock the kernel drops
/// however the process ends) and, holding it, removes the staged files a killed run left
/// (".timeseries.csv.tmp" and the like: nothing else can be writing them).
class OutputDir {
  public:
    /// Creates the folder if needed and takes it; throws core::IoError if it cannot be
    /// created or written, or another run is writing into it.
    explicit OutputDir(std::filesystem::path dir);
    ~OutputDir();
    OutputDir(const OutputDir&) = delete;
    OutputDir& operator=(const OutputDir&) = delete;

    /// The temporary path to write `name` to.
    std::filesystem::path stage(const std::string& name);
    /// Writes `text` to the staged file `name`.
    void write_text(const std::string& name, const std::string& text);
    /// Writes `j` (indented) to the staged file `name`; throws core::SolverError naming the
    /// key of the first number that is NaN or infinite (JSON has no such numbers).
    void write_json(const std::string& name, const nlohmann::ordered_json& j);
    /// Renames every staged file into place.
    void commit();
    const std::filesystem::path& dir() const { return dir_; }

  private:
    std::filesystem::path dir_;
    std::vector<std::string> staged_;
    std::vector<std::filesystem::path> created_;
    bool committed_ = false;
    int lock_fd_ = -1;  // the folder, flock()ed while this run writes into it
};

}  // namespace packetgrid::sim
