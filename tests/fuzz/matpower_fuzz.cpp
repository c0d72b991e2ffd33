// SPDX-License-Identifier: MIT
// The MATPOWER reader: any bytes give a case or a core::ConfigError, never another
// exception, a crash or undefined behaviour; a case read is written and read back to the
// same text (the writer's promise).
#include <cstdint>
#include <string>

#include "fuzz_check.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/grid/matpower_reader.hpp"

using namespace packetgrid;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    grid::Case c;
    try {
        c = grid::parse_matpower(text, "fuzz.m");
    } catch (const core::ConfigError&) {
        return 0;
    }
    const std::string once = grid::to_matpower(c, "fuzz", "");
    std::string again;
    try {
        again = grid::to_matpower(grid::parse_matpower(once, "fuzz.m"), "fuzz", "");
    } catch (const core::ConfigError& e) {
        std::fprintf(stderr, "%s\n", e.what());
        PG_FUZZ_CHECK(false, "a written case reads back");
    }
    PG_FUZZ_CHECK(again == once, "writing is a fixed point");
    return 0;
}
