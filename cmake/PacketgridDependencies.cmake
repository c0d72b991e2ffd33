# Every dependency is a Debian 12 package (tools/install-deps.sh); nothing is downloaded.
find_package(Threads REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus 3.3 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# Boost.Beast and Asio (header-only in libboost-dev 1.74) for the networked layout, over
# OpenSSL 3 (libssl-dev) for TLS; SQLite (libsqlite3-dev) for credentials and durable state.
find_package(Boost 1.74 REQUIRED)
find_package(OpenSSL 3 REQUIRED)
find_package(SQLite3 REQUIRED)
# SuiteSparse KLU (libsuitesparse-dev 5.12) for the phasor solver's sparse LU: Debian ships
# neither a CMake package nor a pkg-config file for it, so its parts are found by hand.
find_path(KLU_INCLUDE_DIR klu.h PATH_SUFFIXES suitesparse REQUIRED)
set(KLU_LIBRARIES "")
foreach(part klu amd colamd btf suitesparseconfig)
    find_library(KLU_${part}_LIBRARY ${part} REQUIRED)
    list(APPEND KLU_LIBRARIES ${KLU_${part}_LIBRARY})
endforeach()
if(NOT TARGET SuiteSparse::KLU)
    add_library(SuiteSparse::KLU INTERFACE IMPORTED)
    set_target_properties(SuiteSparse::KLU PROPERTIES
        INTERFACE_INCLUDE_DIRECTORIES "${KLU_INCLUDE_DIR}"
        INTERFACE_LINK_LIBRARIES "${KLU_LIBRARIES}")
endif()
# Ipopt (coinor-libipopt-dev) ships a pkg-config file, no CMake package.
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
# The sharded VPP's coordination plane: NATS (libnats-dev; the tests start Debian's
# nats-server). Through pkg-config: the package's CMake file names a static library Debian
# does not ship, and refuses to load.
pkg_check_modules(NATS REQUIRED IMPORTED_TARGET libnats)
# Devices over MQTT (libmosquitto-dev): the emulator's MQTT links.
pkg_check_modules(MOSQUITTO REQUIRED IMPORTED_TARGET libmosquitto)
# The Python front: Debian's Python 3 (/usr/bin/python3, whatever python3 comes first on
# PATH) with python3-dev, python3-numpy, and pybind11-dev's CMake package.
if(PACKETGRID_BUILD_PYTHON)
    set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "The Python the front is built for")
    find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
    find_package(pybind11 2.10 CONFIG REQUIRED)
endif()
if(PACKETGRID_BUILD_TESTS)
    find_package(GTest REQUIRED)
endif()
if(PACKETGRID_BUILD_BENCHMARKS)
    find_package(benchmark REQUIRED)
endif()
