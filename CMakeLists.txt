cmake_minimum_required(VERSION 3.25)
project(packetgrid VERSION 0.1.0 LANGUAGES CXX)

# packetgrid: packetized energy management, VPPs, grid frequency control and MPC.
# Layout and contracts: docs/architecture.md. One static library per module under src/packetgrid.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PACKETGRID_WERROR "Treat compiler warnings as errors" OFF)
option(PACKETGRID_BUILD_TESTS "Build the GoogleTest suites" ON)
option(PACKETGRID_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(PACKETGRID_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PACKETGRID_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; tools/fuzz.sh)" OFF)
option(PACKETGRID_BUILD_PYTHON "Build the Python front (python/, docs/python.md)" ON)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(PacketgridWarnings)
include(PacketgridSanitizers)
include(PacketgridDependencies)
include(PacketgridModule)

add_subdirectory(src/packetgrid)
add_subdirectory(apps/packetgrid)
if(PACKETGRID_BUILD_PYTHON)
    add_subdirectory(python)
endif()

if(PACKETGRID_BUILD_TESTS)
    enable_testing()
    add_subdirectory(tests)
endif()
if(PACKETGRID_BUILD_BENCHMARKS)
    add_subdirectory(bench)
endif()
if(PACKETGRID_FUZZ)
    add_subdirectory(tests/fuzz)
endif()
