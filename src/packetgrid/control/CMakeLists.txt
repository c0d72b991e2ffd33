add_library(packetgrid_control STATIC agc.cpp)
add_library(packetgrid::control ALIAS packetgrid_control)
target_link_libraries(packetgrid_control
    PUBLIC packetgrid::grid
    PRIVATE packetgrid_warnings)
