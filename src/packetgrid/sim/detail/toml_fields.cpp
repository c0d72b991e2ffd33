// SPDX-License-Identifier: MIT
#include "packetgrid/sim/detail/toml_fields.hpp"

#include <cmath>
#include <limits>
#include <sstream>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::sim::detail {

using core::ConfigError;

SourcePosition position_of(const toml::source_region& src) {
    SourcePosition p;
    p.file = src.path ? *src.path : std::string("<input>");
    p.line = static_cast<int>(src.begin.line);
    p.column = static_cast<int>(src.begin.column);
    return p;
}

std::string where(const SourcePosition& p) {
    std::ostringstream os;
    os << p.file;
    if (p.line > 0) os << ':' << p.line << ':' << p.column;
    return os.str();
}

namespace {
// A refusal placed at the table `path` and the position `p` it was written at.
core::Refusal located(core::Refusal why, const std::string& path, const SourcePosition& p) {
    why.file = p.file;
    why.line = p.line;
    why.column = p.column;
    why.path = path;
    return why;
}
}  // namespace

TomlReader::TomlReader(const toml::table& table,
                       std::string path,
                       std::map<std::string, SourcePosition>* positions)
    : table_(table), path_(std::move(path)), positions_(positions) {
    if (positions_ != nullptr) (*positions_)[path_] = position_of(table_.source());
}

const toml::node* TomlReader::find(const char* key) {
    used_.insert(key);
    const toml::node* n = table_.get(key);
    if (n != nullptr && positions_ != nullptr)
        (*positions_)[path_.empty() ? std::string(key) : path_ + "." + key] =
            position_of(n->source());
    return n;
}

void TomlReader::type_error(const char* key, const toml::node& node, const char* expected) const {
    std::ostringstream os, type;
    const SourcePosition p = position_of(node.source());
    os << where(p) << ": " << path_ << (path_.empty() ? "" : ".") << key << " must be " << expected
       << ", got " << node.type();
    type << node.type();
    throw ConfigError::worded(
        os.str(),
        located(core::Refusal::of(key, type.str(), std::string("must be ") + expected), path_, p));
}

namespace {
bool to_number(const toml::node& n, double& out) {
    if (auto v = n.value_exact<double>()) {
        out = *v;
    } else if (auto i = n.value_exact<std::int64_t>()) {
        out = static_cast<double>(*i);
    } else {
        return false;
    }
    return std::isfinite(out);
}
// An integer, or a number with an integral value in int's range (bus lists written as 6.0).
bool to_int(const toml::node& n, int& out) {
    double x = 0.0;
    if (!to_number(n, x) || x != std::round(x) || x < std::numeric_limits<int>::min() ||
        x > std::numeric_limits<int>::max())
        return false;
    out = static_cast<int>(x);
    return true;
}
}  // namespace

bool TomlReader::read(const char* key, double& value) {
    const toml::node* n = find(key);
    if (n == nullptr) return false;
    if (!to_number(*n, value)) type_error(key, *n, "a finite number");
    return true;
}

bool TomlReader::read(const char* key, std::int64_t& value) {
    const toml::node* n = find(key);
    if (n == nullptr) return false;
    if (auto i = n->value_exact<std::int64_t>()) {
        value = *i;
    } else {
        type_error(key, *n, "an integer");
    }
    return true;
}

bool TomlReader::read(const char* key, int& value) {
    std::int64_t v = value;
    if (!read(key, v)) return false;
    if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
        refuse(core::Refusal::of(key, std::to_string(v), "an integer of 32 bits"));
    value = static_cast<int>(v);
    return true;
}

bool TomlReader::read(const char* key, std::uint64_t& value) {
    std::int64_t v = static_cast<std::int64_t>(value);
    if (!read(key, v)) return false;
    if (v < 0) refuse(core::Refusal::of(key, std::to_string(v), std::string(key) + " >= 0"));
    value = static_cast<std::uint64_t>(v);
    return true;
}

bool TomlReader::read(const char* key, bool& value) {
    const toml::node* n = find(key);
    if (n == nullptr) return false;
    if (auto b = n->value_exact<bool>()) {
        value = *b;
    } else {
        type_error(key, *n, "true or false");
    }
    return true;
}

bool TomlReader::read(const char* key, std::string& value) {
    const toml::node* n = find(key);
    if (n == nullptr) return false;
    if (auto s = n->value_exact<std::string>()) {
        value = *s;
    } else {
        type_error(key, *n, "a string");
    }
    return true;
}

namespace {
// The elements of an array node, each converted by `to` (false: not of its type).
template <class T, class To>
bool elements(const toml::array& a, std::vector<T>& out, To to, const toml::node** bad) {
    out.clear();
    for (const auto& e : a) {
        T x{};
        if (!to(e, x)) {
            *bad = &e;
            return false;
        }
        out.push_back(x);
    }
    return true;
}
}  // namespace

bool TomlReader::read(const char* key, std::vector<double>& value) {
    const toml::node* n = find(key);
    if (n == nullptr) return false;
    const toml::array* a = n->as_array();
    if (a == nullptr) type_error(key, *n, "an array of numbers");
    std::vector<double> out;
    const toml::node* bad = nullptr;
    if (!elements(*a, out, to_number, &bad)) type_error(key, *bad, "a finite number (in an array)");
    value = std::move(out);
    return true;
}

bool TomlReader::read(const char* key, std::vector<int>& value) {
    const toml::node* n = find(key);
    if (n == nullptr) return false;
    const toml::array* a = n->as_array();
    if (a == nullptr) type_error(key, *n, "an array of integers");
    std::vector<int> out;
    const toml::node* bad = nullptr;
    if (!elements(*a, out, to_int, &bad)) type_error(key, *bad, "an integer (in an array)");
    value = std::move(out);
    return true;
}

bool TomlReader::read(const char* key, std::vector<std::vector<double>>& value) {
    const toml::node* n = find(key);
    if (n == nullptr) return false;
    const toml::array* a = n->as_array();
    if (a == nullptr) type_error(key, *n, "an array of arrays of numbers");
    std::vector<std::vector<double>> out;
    for (const auto& row : *a) {
        const toml::array* r = row.as_array();
        if (r == nullptr) type_error(key, row, "an array of numbers (a row)");
        const toml::node* bad = nullptr;
        if (!elements(*r, out.emplace_back(), to_number, &bad))
            type_error(key, *bad, "a finite number (in a row)");
    }
    value = std::move(out);
    return true;
}

const toml::table* TomlReader::table(const char* key) {
    const toml::node* n = find(key);
    if (n == nullptr) return nullptr;
    if (!n->is_table()) type_error(key, *n, "a table");
    return n->as_table();
}

std::vector<const toml::table*> TomlReader::array_of_tables(const char* key) {
    const toml::node* n = find(key);
    std::vector<const toml::table*> out;
    if (n == nullptr) return out;
    // `key = []` is an empty array of tables (toml++ does not call it one): the resolved
    // TOML writes a scenario without VPPs so, and must read it back (scenario_fuzz).
    if (const toml::array* a = n->as_array();
        a != nullptr && (a->empty() || a->is_array_of_tables())) {
        for (const auto& e : *a) out.push_back(e.as_table());
        return out;
    }
    type_error(key, *n, "an array of tables");
}

std::vector<std::string> TomlReader::keys() const {
    std::vector<std::string> out;
    for (const auto& [k, v] : table_) out.emplace_back(k.str());
    return out;
}

void TomlReader::finish() const {
    for (const auto& [k, v] : table_) {
        if (used_.count(std::string(k.str())) == 0) {
            std::ostringstream os;
            // A key an override added has no position of its own; its value has the --set.
            const SourcePosition p = position_of(k.source().path ? k.source() : v.source());
            os << where(p) << ": unknown key '" << k.str() << "' in "
               << (path_.empty() ? std::string("the scenario's top level") : path_)
               << "; known keys:";
            for (const auto& u : used_) os << ' ' << u;
            throw ConfigError::worded(
                os.str(), located(core::Refusal::of(std::string(k.str()), "(unknown key)",
                                                    "a known key of its table"),
                                  path_, p));
        }
    }
}

void TomlReader::refuse(core::Refusal why) const {
    const toml::node* n = table_.get(why.key);
    throw ConfigError(
        located(std::move(why), path_, position_of(n != nullptr ? n->source() : table_.source())));
}

void TomlWriter::put(const char* key, const std::vector<double>& value) {
    toml::array a;
    for (double x : value) a.push_back(x);
    table_.insert_or_assign(key, std::move(a));
}

void TomlWriter::put(const char* key, const std::vector<int>& value) {
    // Written as floats, as every earlier version wrote bus lists, so that resolved files
    // of the same scenario compare byte for byte across versions; the reader takes both.
    toml::array a;
    for (int x : value) a.push_back(static_cast<double>(x));
    table_.insert_or_assign(key, std::move(a));
}

void TomlWriter::put(const char* key, const std::vector<std::vector<double>>& value) {
    toml::array a;
    for (const auto& row : value) {
        toml::array r;
        for (double x : row) r.push_back(x);
        a.push_back(std::move(r));
    }
    table_.insert_or_assign(key, std::move(a));
}

namespace {

// Splits "vpp[0].devices.1.count" into {"vpp", "0", "devices", "1", "count"}.
std::vector<std::string> split_path(const std::string& key) {
    std::vector<std::string> parts;
    std::string cur;
    for (char c : key) {
        if (c == '.' || c == '[' || c == ']') {
            if (!cur.empty()) parts.push_back(cur);
            cur.clear();
        } else {
            cur.push_back(c);
        }
    }
    if (!cur.empty()) parts.push_back(cur);
    return parts;
}

bool is_index(const std::string& s) {
    return !s.empty() && s.find_first_not_of("0123456789") == std::string::npos;
}

}  // namespace

void apply_override(toml::table& root, const std::string& assignment) {
    const auto eq = assignment.find('=');
    if (eq == std::string::npos || eq == 0)
        throw ConfigError("--set '" + assignment + "': expected key=value");
    const std::string key = assignment.substr(0, eq);
    const std::string text = assignment.substr(eq + 1);
    const auto parts = split_path(key);
    if (parts.empty() || is_index(parts.back()))
        throw ConfigError("--set '" + assignment + "': the key must end in a name");
    toml::table fragment;
    const std::string source = "--set " + assignment;
    try {
        fragment = toml::parse("v = " + text, source);
    } catch (const toml::parse_error&) {
        toml::table t;
        t.insert("v", text);
        fragment = std::move(t);
    }
    toml::node* cur = &root;
    for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
        const std::string& p = parts[i];
        if (toml::array* a = cur->as_array()) {
            if (!is_index(p))
                throw ConfigError("--set '" + assignment + "': '" + p + "' must be an array index");
            const auto idx = std::stoul(p);
            if (idx >= a->size())
                throw ConfigError("--set '" + assignment + "': index " + p +
                                  " is past the end of the array (" + std::to_string(a->size()) +
                                  " entries)");
            cur = a->get(idx);
        } else if (toml::table* t = cur->as_table()) {
            if (t->get(p) == nullptr) t->insert(p, toml::table{});
            cur = t->get(p);
        } else {
            throw ConfigError("--set '" + assignment + "': '" + p + "' is not a table or array");
        }
    }
    toml::table* target = cur->as_table();
    if (target == nullptr)
        throw ConfigError("--set '" + assignment + "': the parent is not a table");
    target->insert_or_assign(parts.back(), std::move(*fragment.get("v")));
}

}  // namespace packetgrid::sim::detail
