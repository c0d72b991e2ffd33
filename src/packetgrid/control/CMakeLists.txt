add_library(packetgrid_control STATIC agc.cpp qp.cpp interior_point.cpp ipopt_qp.cpp mpc.cpp dc_opf.cpp)
add_library(packetgrid::control ALIAS packetgrid_control)
target_link_libraries(packetgrid_control
    PUBLIC packetgrid::grid
    PRIVATE PkgConfig::IPOPT fmt::fmt packetgrid_warnings)
