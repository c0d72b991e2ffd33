# packetgrid_module(<name> SOURCES ... [PUBLIC ...] [PRIVATE ...]): one module, one static
# library packetgrid_<name> (alias and exported name packetgrid::<name>), installed into the
# packetgridTargets export set. Warnings apply to our own build only.
include(GNUInstallDirs)
function(packetgrid_module name)
    cmake_parse_arguments(M "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
    add_library(packetgrid_${name} STATIC ${M_SOURCES})
    add_library(packetgrid::${name} ALIAS packetgrid_${name})
    set_target_properties(packetgrid_${name} PROPERTIES EXPORT_NAME ${name})
    target_link_libraries(packetgrid_${name}
        PUBLIC ${M_PUBLIC}
        PRIVATE ${M_PRIVATE} $<BUILD_INTERFACE:packetgrid_warnings>)
    install(TARGETS packetgrid_${name} EXPORT packetgridTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
endfunction()
