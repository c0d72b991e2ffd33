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
/// an empty folder it created.
class OutputDir {
  public:
    /// Creates the folder if needed; throws core::IoError if it cannot be created or written.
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
};

}  // namespace packetgrid::sim
