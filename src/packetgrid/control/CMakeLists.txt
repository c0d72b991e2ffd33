packetgrid_module(control
    SOURCES agc.cpp qp.cpp interior_point.cpp ipopt_qp.cpp mpc.cpp dc_opf.cpp
    PUBLIC packetgrid::grid
    PRIVATE PkgConfig::IPOPT fmt::fmt)
