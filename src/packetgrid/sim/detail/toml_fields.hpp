// SPDX-License-Identifier: MIT
#pragma once

// Internal to the sim module: the visitors (core/fields.hpp) that read a TOML table into an
// options struct and write one back, and the --set override. A key the reader never asks
// for is an error, so a typo never becomes a silently ignored default.

#include <toml++/toml.h>

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "packetgrid/core/fields.hpp"
#include "packetgrid/sim/scenario.hpp"

namespace packetgrid::sim::detail {

/// The position of a TOML node (or the --set override that made it).
SourcePosition position_of(const toml::source_region& src);
/// "file:line:col" of a position.
std::string where(const SourcePosition& p);

/// Reads the fields of one TOML table; `path` names it in messages ("vpp[0].coordinator").
/// Every key and the table's own position are recorded in `positions` (may be null), for
/// the messages of checks made after loading.
class TomlReader {
  public:
    TomlReader(const toml::table& table,
               std::string path,
               std::map<std::string, SourcePosition>* positions);

    template <class T>
    void operator()(const char* key, T& value, const core::FieldInfo&) {
        read(key, value);
    }
    template <class E>
    void operator()(const char* key, E& value, const core::FieldInfo&, core::EnumNames<E> names) {
        std::string text = core::enum_name(names, value);
        if (read(key, text) && !core::parse_enum(names, text, &value))
            refuse(core::Refusal::of(key, core::value_text(text),
                                     "one of " + core::enum_choices(names)));
    }
    /// Rules are checked once a struct is read (check()), not field by field.
    template <class T>
    void rule(const char*, const T&, bool, const char*) {}

    /// Reads `key` if present (true) with a type check; absent keys keep their default.
    bool read(const char* key, double& value);
    bool read(const char* key, int& value);
    bool read(const char* key, std::int64_t& value);
    bool read(const char* key, std::uint64_t& value);
    bool read(const char* key, bool& value);
    bool read(const char* key, std::string& value);
    bool read(const char* key, std::vector<double>& value);
    bool read(const char* key, std::vector<int>& value);
    bool read(const char* key, std::vector<std::vector<double>>& value);

    /// Reads every field of `options`' list, then checks it (is_valid): a refusal is placed
    /// at the key it names.
    template <class Options>
    void read_fields(Options& options) {
        options.visit(*this);
    }
    template <class Options>
    void check(const Options& options) const {
        core::Refusal why;
        if (!options.is_valid(&why)) refuse(std::move(why));
    }

    /// A sub-table (marked as used); nullptr when absent. Throws if `key` is not a table.
    const toml::table* table(const char* key);
    /// An array of tables (marked as used); empty when absent.
    std::vector<const toml::table*> array_of_tables(const char* key);
    /// Every key of the table (for tables of free keys, such as [mpc.deviation_cost]).
    std::vector<std::string> keys() const;

    /// Throws ConfigError naming the first key that no field asked for.
    void finish() const;
    /// Throws ConfigError with `why` placed at its key in this table (or at the table when
    /// the key is absent, or names a field of another table).
    [[noreturn]] void refuse(core::Refusal why) const;

    const std::string& path() const { return path_; }

  private:
    const toml::node* find(const char* key);
    [[noreturn]] void type_error(const char* key,
                                 const toml::node& node,
                                 const char* expected) const;

    const toml::table& table_;
    std::string path_;
    std::map<std::string, SourcePosition>* positions_;
    std::set<std::string> used_;
};

/// Writes the fields of a struct's list into a TOML table (scenario.resolved.toml).
class TomlWriter {
  public:
    explicit TomlWriter(toml::table& table) : table_(table) {}

    template <class T>
    void operator()(const char* key, const T& value, const core::FieldInfo&) {
        put(key, value);
    }
    template <class E>
    void operator()(const char* key,
                    const E& value,
                    const core::FieldInfo&,
                    core::EnumNames<E> names) {
        put(key, std::string(core::enum_name(names, value)));
    }
    template <class T>
    void rule(const char*, const T&, bool, const char*) {}

    template <class Options>
    void write_fields(const Options& options) {
        core::visit_const(options, *this);
    }

    void put(const char* key, double value) { table_.insert_or_assign(key, value); }
    void put(const char* key, int value) { table_.insert_or_assign(key, std::int64_t{value}); }
    void put(const char* key, std::int64_t value) { table_.insert_or_assign(key, value); }
    void put(const char* key, std::uint64_t value) {
        table_.insert_or_assign(key, static_cast<std::int64_t>(value));
    }
    void put(const char* key, bool value) { table_.insert_or_assign(key, value); }
    void put(const char* key, const std::string& value) { table_.insert_or_assign(key, value); }
    void put(const char* key, const std::vector<double>& value);
    void put(const char* key, const std::vector<int>& value);
    void put(const char* key, const std::vector<std::vector<double>>& value);

  private:
    toml::table& table_;
};

/// Applies one `--set key=value` override to a parsed scenario. Keys are dotted paths with
/// optional array indices ("vpp[0].devices[1].count" or "vpp.0.devices.1.count"); the value
/// is read as a TOML value, or as a string when it does not parse as one.
void apply_override(toml::table& root, const std::string& assignment);

}  // namespace packetgrid::sim::detail
