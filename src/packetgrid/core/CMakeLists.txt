configure_file(version.hpp.in ${PROJECT_BINARY_DIR}/generated/packetgrid/core/version.hpp @ONLY)
packetgrid_module(core SOURCES rng.cpp thread_pool.cpp PUBLIC Threads::Threads)
target_include_directories(packetgrid_core PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src>
    $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
install(FILES ${PROJECT_BINARY_DIR}/generated/packetgrid/core/version.hpp
    DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/packetgrid/core)
