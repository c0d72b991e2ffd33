packetgrid_module(grid
    SOURCES case.cpp matpower_reader.cpp psse_raw_reader.cpp dc_power_flow.cpp ac_power_flow.cpp dynamics.cpp
            grid_bookkeeping.cpp synthetic_case.cpp
    PUBLIC packetgrid::core Eigen3::Eigen
    PRIVATE fmt::fmt)
