// SPDX-License-Identifier: MIT
#pragma once

// Helpers for `Options::is_valid(std::string* why)`: every component validates its plain
// options struct up front and explains a refusal with the field's name, its value and the
// rule it breaks ("water_heater.power_kw = -1 violates power_kw > 0").

#include <cmath>
#include <sstream>
#include <string>

namespace packetgrid::core {

/// Writes the refusal into `why` (when given) and returns false, for use in `is_valid`.
template <class T>
bool refuse(std::string* why, const char* name, const T& value, const char* rule) {
    if (why != nullptr) {
        std::ostringstream os;
        os.precision(12);
        os << name << " = " << value << " violates " << rule;
        *why = os.str();
    }
    return false;
}

}  // namespace packetgrid::core

// Checks one field; on failure records "<field> = <value> violates <rule>" and returns false.
// NaN fails every check because each condition is written so that NaN makes it false.
#define PG_CHECK_OPTION(why, field, condition)                                               \
    do {                                                                                     \
        if (!(condition)) return ::packetgrid::core::refuse(why, #field, field, #condition); \
    } while (false)
