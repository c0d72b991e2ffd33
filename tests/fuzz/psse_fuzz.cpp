// SPDX-License-Identifier: MIT
// The PSS/E readers and the phasor solver's start: any bytes read as a RAW file give a case
// or a core::ConfigError; read as a DYR file, bound to a fixed two-bus case and simulated
// for a few steps, they give a run or a core::Error (ConfigError, SolverError), never another
// exception, a crash or undefined behaviour.
#include <cstdint>
#include <string>

#include "fuzz_check.hpp"
#include "packetgrid/core/errors.hpp"
#include "packetgrid/grid/psse_raw_reader.hpp"
#include "packetgrid/phasor/dynamic_models.hpp"
#include "packetgrid/phasor/transient_simulation.hpp"

using namespace packetgrid;

namespace {

const grid::Case& two_bus() {
    static const grid::Case c =
        grid::parse_psse_raw(
            "0, 100.00, 33, 0, 0, 60.00 / fuzz\nt\nt\n"
            "1,'A', 138.0, 3, 1, 1, 1, 1.00, 0.0, 1.1, 0.9, 1.1, 0.9\n"
            "2,'B', 138.0, 2, 1, 1, 1, 1.00, 0.0, 1.1, 0.9, 1.1, 0.9\n"
            "0 / END OF BUS DATA\n2,'1',1,1,1, 50.0, 10.0, 0, 0, 0, 0, 1, 1, 0\n"
            "0 / END OF LOAD DATA\n0 / END OF FIXED SHUNT DATA\n"
            "1,'1', 0, 0, 999, -999, 1.0, 0, 100, 0, 0.0001, 0, 0, 1, 1, 100, 999, -999\n"
            "2,'1', 80, 0, 999, -999, 1.0, 0, 100, 0, 0.25, 0, 0, 1, 1, 100, 999, -999\n"
            "0 / END OF GENERATOR DATA\n1, 2,'1', 0.01, 0.1, 0.0, 0, 0, 0, 0, 0, 0, 0, 1\n"
            "0 / END OF BRANCH DATA\n0 / END OF TRANSFORMER DATA\nQ\n",
            "fuzz.raw")
            .c;
    return c;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    try {
        const grid::PsseCase p = grid::parse_psse_raw(text, "fuzz.raw");
        PG_FUZZ_CHECK(!p.c.buses.empty(), "a case read has buses");
    } catch (const core::ConfigError&) {
    }
    try {
        const phasor::DyrFile dyr = phasor::parse_dyr(text, "fuzz.dyr");
        const phasor::DynamicModels m = phasor::bind_dynamic_models(two_bus(), dyr);
        phasor::TransientOptions o;
        o.step_s = 0.01;
        phasor::TransientSimulation sim(two_bus(), m, o);
        sim.advance_to(0.05);
    } catch (const core::Error&) {
    }
    return 0;
}
