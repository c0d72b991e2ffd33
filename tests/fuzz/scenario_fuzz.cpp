// SPDX-License-Identifier: MIT
// The TOML scenario loader (docs/scenario.md): any bytes give a scenario or a
// core::ConfigError, never another exception or a crash; a scenario read back from its
// resolved TOML resolves to the same text.
#include <cstdint>
#include <string>

#include "fuzz_check.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/sim/scenario.hpp"

using namespace packetgrid;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    sim::Scenario sc;
    try {
        sc = sim::parse_scenario(text, "fuzz.toml");
    } catch (const core::ConfigError&) {
        return 0;
    }
    const std::string once = sim::resolved_toml(sc);
    std::string again;
    try {
        again = sim::resolved_toml(sim::parse_scenario(once, "fuzz.toml"));
    } catch (const core::ConfigError& e) {
        std::fprintf(stderr, "%s\nin the resolved text:\n%s\n", e.what(), once.c_str());
        PG_FUZZ_CHECK(false, "a resolved scenario reads back");
    }
    PG_FUZZ_CHECK(again == once, "resolving is a fixed point");
    return 0;
}
