# packetgrid_module(<name> SOURCES ... [PUBLIC ...] [PRIVATE ...]): one module, one static
# library packetgrid_<name> (alias and exported name packetgrid::<name>), installed into the
# packetgridTargets export set. Warnings apply to our own build only.
include(GNUInstallDirs)
function(packetgrid_module name)
    cmake_parse_arguments(M "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
    add_library(packetgrid_${name} STATIC ${M_SOURCES})
    add_library(packetgrid::${name} ALIAS packetgrid_${name})
    set_target_properties(packetgrid_${name} PROPERTIES EXPORT_NAME ${name})
    # Position-independent, for the Python extension (a shared object) to link them. Without
    # semantic interposition, which -fPIC would otherwise assume of every global function,
    # GCC inlines and optimizes across functions as it does in an executable.
    set_target_properties(packetgrid_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
    target_compile_options(packetgrid_${name} PRIVATE
        $<$<CXX_COMPILER_ID:GNU>:-fno-semantic-interposition>)
    target_link_libraries(packetgrid_${name}
        PUBLIC ${M_PUBLIC}
        PRIVATE ${M_PRIVATE} $<BUILD_INTERFACE:packetgrid_warnings>)
    install(TARGETS packetgrid_${name} EXPORT packetgridTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
endfunction()
