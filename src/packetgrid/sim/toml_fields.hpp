// SPDX-License-Identifier: MIT
#pragma once

// Strict reading and writing of TOML tables against a list of fields.
//
// Every options struct of a scenario lists its fields once, in a `visit_fields(V&, T&)`
// function; the same list drives the reader (which refuses unknown keys and wrong types with
// file:line:col), the writer of scenario.resolved.toml, and the error locations of
// `is_valid` refusals. A key the reader never asks for is an error, so a typo never becomes
// a silently ignored default.

#include <toml++/toml.h>

#include <cstdint>
#include <set>
#include <string>
#include <vector>

namespace packetgrid::sim {

/// "file:line:col" of a TOML node (or "--set ..." for command-line overrides).
std::string where(const toml::source_region& src);

/// Reads fields from one TOML table; `path` names it in messages ("vpp[0].coordinator").
class TomlReader {
  public:
    TomlReader(const toml::table& table, std::string path);

    void operator()(const char* key, double& value);
    void operator()(const char* key, std::int64_t& value);
    void operator()(const char* key, bool& value);
    void operator()(const char* key, std::string& value);
    void operator()(const char* key, std::vector<double>& value);
    void operator()(const char* key, std::vector<std::vector<double>>& value);

    /// A sub-table (marked as used); nullptr when absent. Throws if `key` is not a table.
    const toml::table* table(const char* key);
    /// An array of tables (marked as used); empty when absent.
    std::vector<const toml::table*> array_of_tables(const char* key);

    /// Throws ConfigError naming the first key that no field asked for.
    void finish() const;
    /// Throws ConfigError at the key named at the start of `why` (an is_valid message), or
    /// at the table when that key is absent.
    [[noreturn]] void refuse(const std::string& why) const;

    const std::string& path() const { return path_; }
    std::string where_table() const;

  private:
    const toml::node* find(const char* key);
    [[noreturn]] void type_error(const char* key,
                                 const toml::node& node,
                                 const char* expected) const;

    const toml::table& table_;
    std::string path_;
    std::set<std::string> used_;
};

/// Writes fields into a TOML table (for scenario.resolved.toml).
class TomlWriter {
  public:
    explicit TomlWriter(toml::table& table) : table_(table) {}
    void operator()(const char* key, const double& value) { table_.insert_or_assign(key, value); }
    void operator()(const char* key, const std::int64_t& value) {
        table_.insert_or_assign(key, value);
    }
    void operator()(const char* key, const bool& value) { table_.insert_or_assign(key, value); }
    void operator()(const char* key, const std::string& value) {
        table_.insert_or_assign(key, value);
    }
    void operator()(const char* key, const std::vector<double>& value);
    void operator()(const char* key, const std::vector<std::vector<double>>& value);

  private:
    toml::table& table_;
};

/// Applies one `--set key=value` override to a parsed scenario. Keys are dotted paths with
/// optional array indices ("vpp[0].devices[1].count" or "vpp.0.devices.1.count"); the value
/// is read as a TOML value, or as a string when it does not parse as one.
void apply_override(toml::table& root, const std::string& assignment);

}  // namespace packetgrid::sim
