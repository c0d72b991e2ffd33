// SPDX-License-Identifier: MIT
#pragma once

// Field lists. An options struct that is read from a scenario lists its keyed fields once,
// in a `visit` member, with each field's key, its unit, a line of documentation and the
// rules its values obey:
//
//   template <class V>
//   void visit(V& v) {
//       v("power_kw", power_kw, {"kW", "element power"});
//       v("rule", rule, {"", "decision rule"}, kCoordinatorRuleNames);  // an enum, by name
//       PG_RULE(v, power_kw, power_kw > 0.0 && power_kw <= 100.0);
//   }
//
// That one list drives the scenario reader (which refuses unknown keys and wrong types with
// file:line:col), the writer of scenario.resolved.toml, the key tables of docs/scenario.md
// (generated from it) and is_valid (check_rules below). A visitor provides
//
//   void operator()(const char* key, T& field, const FieldInfo& info);
//   void operator()(const char* key, E& field, const FieldInfo& info, EnumNames<E> names);
//   void rule(const char* key, const T& value, bool ok, const char* text);
//
// for T in double, int, std::int64_t, bool, std::string, std::vector<double>,
// std::vector<int> and std::vector<std::vector<double>>. Rules come after the fields, so a
// reader that evaluates them sees the values it read. A rule that needs more than the struct
// (a packet length against the scenario's device step) lives in is_valid after check_rules.

#include <span>
#include <string>
#include <utility>

#include "packetgrid/core/options.hpp"

namespace packetgrid::core {

/// What a field is, for readers and the generated documentation.
struct FieldInfo {
    const char* unit = "";  ///< "kW", "s", "MW", ...; "" for counts, names and flags
    const char* doc = "";   ///< one line: what the field is
};

/// The names of an enum's values, in the order the documentation lists them.
template <class E>
using EnumNames = std::span<const std::pair<E, const char*>>;

/// The name of `value` ("?" if the table lacks it).
template <class E>
const char* enum_name(EnumNames<E> names, E value) {
    for (const auto& [e, name] : names)
        if (e == value) return name;
    return "?";
}

/// Parses a name; false if the table lacks it.
template <class E>
bool parse_enum(EnumNames<E> names, const std::string& text, E* value) {
    for (const auto& [e, name] : names)
        if (text == name) {
            *value = e;
            return true;
        }
    return false;
}

/// "a, b or c": the names, for a rule's text.
template <class E>
std::string enum_choices(EnumNames<E> names) {
    std::string s;
    for (std::size_t i = 0; i < names.size(); ++i) {
        if (i > 0) s += i + 1 == names.size() ? " or " : ", ";
        s += names[i].second;
    }
    return s;
}

/// A visitor that only evaluates rules: the first one that fails becomes the refusal.
class RuleCheck {
  public:
    explicit RuleCheck(Refusal* why) : why_(why) {}
    template <class T>
    void operator()(const char*, T&, const FieldInfo&) {}
    template <class E>
    void operator()(const char*, E&, const FieldInfo&, EnumNames<E>) {}
    template <class T>
    void rule(const char* key, const T& value, bool ok, const char* text) {
        if (ok || failed_) return;
        failed_ = true;
        if (why_ != nullptr) *why_ = Refusal::of(key, value_text(value), text);
    }
    bool ok() const { return !failed_; }

  private:
    Refusal* why_;
    bool failed_ = false;
};

/// Visits a struct that is not to be changed (writers, checks): visit() is one member for
/// reading and writing, and these visitors never write through it.
template <class T, class V>
void visit_const(const T& options, V& visitor) {
    const_cast<T&>(options).visit(visitor);
}

/// Evaluates the rules of `options`' field list; false with `why` at the first one broken.
template <class T>
bool check_rules(const T& options, Refusal* why) {
    RuleCheck check(why);
    visit_const(options, check);
    return check.ok();
}

}  // namespace packetgrid::core

/// A rule of a field list: `condition` must hold for `field` (whose value a refusal shows).
/// Written so that NaN fails it, like PG_CHECK_OPTION.
#define PG_RULE(v, field, condition) \
    (v).rule(#field, field, static_cast<bool>(condition), #condition)
