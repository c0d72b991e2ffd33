// SPDX-License-Identifier: MIT
#pragma once

// Every component validates its plain options struct up front with
// `bool is_valid(core::Refusal* why = nullptr) const`, and a refusal names the field, its
// value and the rule it breaks ("power_kw = -1 violates power_kw > 0.0"). The rules of a
// struct with a field list are in its visit() member (core/fields.hpp); PG_CHECK_OPTION is
// for the rules of structs without one, and for rules that involve more than a struct.

#include <cmath>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::core {

/// A value as a refusal shows it: numbers with 12 significant digits, strings quoted.
template <class T>
std::string value_text(const T& value) {
    if constexpr (std::is_same_v<T, bool>) {
        return value ? "true" : "false";
    } else if constexpr (std::is_convertible_v<const T&, std::string>) {
        std::string quoted(1, '\'');
        quoted.append(value).push_back('\'');
        return quoted;
    } else if constexpr (std::is_arithmetic_v<T>) {
        std::ostringstream os;
        os.precision(12);
        os << value;
        return os.str();
    } else {
        std::string text(1, '[');
        text.append(std::to_string(value.size())).append(" values]");
        return text;
    }
}

/// Records the refusal into `why` (when given) and returns false, for use in `is_valid`.
template <class T>
bool refuse(Refusal* why, const char* key, const T& value, const char* rule) {
    if (why != nullptr) *why = Refusal::of(key, value_text(value), rule);
    return false;
}

/// Throws ConfigError("<what>: <refusal>") unless `options` is valid: the one
/// validate-then-throw step of every constructor that takes options.
template <class Options>
const Options& require_valid(const Options& options, const char* what) {
    Refusal why;
    if (!options.is_valid(&why)) throw ConfigError(what, std::move(why));
    return options;
}

}  // namespace packetgrid::core

// Checks one field; on failure records "<field> = <value> violates <rule>" and returns false.
// NaN fails every check because each condition is written so that NaN makes it false.
#define PG_CHECK_OPTION(why, field, condition)                                               \
    do {                                                                                     \
        if (!(condition)) return ::packetgrid::core::refuse(why, #field, field, #condition); \
    } while (false)
