# The Python front (docs/python.md): the extension packetgrid._core (pybind11, Debian's
# pybind11-dev) and the pure-Python package around it, laid out in build/python/packetgrid so
# that PYTHONPATH=build/python imports it; `cmake --install` puts the same package under the
# prefix's dist-packages.
# NO_EXTRAS: no LTO or stripping of the bindings alone (the engine is in the static
# libraries, built as everywhere else).
pybind11_add_module(packetgrid_python MODULE NO_EXTRAS
    bindings/module.cpp bindings/errors.cpp bindings/scenario_run.cpp bindings/fleet.cpp
    bindings/power_flow.cpp bindings/interruptible.cpp)
set_target_properties(packetgrid_python PROPERTIES OUTPUT_NAME _core
    LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python/packetgrid)
target_link_libraries(packetgrid_python PRIVATE packetgrid::sim packetgrid::report
    packetgrid::grid packetgrid::control fmt::fmt packetgrid_warnings)
# The package's Python files, copied (re-copied whenever one changes).
set(packetgrid_python_files __init__.py)
foreach(f ${packetgrid_python_files})
    configure_file(packetgrid/${f} ${PROJECT_BINARY_DIR}/python/packetgrid/${f} COPYONLY)
endforeach()

set(PACKETGRID_PYTHON_INSTALL_DIR
    "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages"
    CACHE STRING "Where `cmake --install` puts the packetgrid package, under the prefix")
install(TARGETS packetgrid_python LIBRARY DESTINATION ${PACKETGRID_PYTHON_INSTALL_DIR}/packetgrid)
foreach(f ${packetgrid_python_files})
    install(FILES packetgrid/${f} DESTINATION ${PACKETGRID_PYTHON_INSTALL_DIR}/packetgrid)
endforeach()
