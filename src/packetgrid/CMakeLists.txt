# One static library per module; dependency arrows point one way:
# core <- pem <- net; core <- grid <- phasor, control <- sim; net, sim <- hil <- apps;
# sim <- report <- apps, python (docs/architecture.md).
add_subdirectory(core)
add_subdirectory(pem)
add_subdirectory(grid)
add_subdirectory(phasor)
add_subdirectory(control)
add_subdirectory(sim)
add_subdirectory(report)
add_subdirectory(net)
add_subdirectory(hil)

# `cmake --install`: the libraries, the public headers (never a module's detail/) and a
# CMake package, so that find_package(packetgrid) works from the install tree.
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/packetgrid
    FILES_MATCHING PATTERN "*.hpp" PATTERN "detail" EXCLUDE)
include(CMakePackageConfigHelpers)
set(packetgrid_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/packetgrid)
install(EXPORT packetgridTargets NAMESPACE packetgrid:: DESTINATION ${packetgrid_cmake_dir})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/packetgridConfig.cmake.in
    ${PROJECT_BINARY_DIR}/packetgridConfig.cmake INSTALL_DESTINATION ${packetgrid_cmake_dir})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/packetgridConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/packetgridConfig.cmake
    ${PROJECT_BINARY_DIR}/packetgridConfigVersion.cmake DESTINATION ${packetgrid_cmake_dir})
