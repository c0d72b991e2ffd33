add_library(packetgrid_grid STATIC case.cpp matpower_reader.cpp dc_power_flow.cpp
                                   ac_power_flow.cpp dynamics.cpp synthetic_case.cpp)
add_library(packetgrid::grid ALIAS packetgrid_grid)
target_link_libraries(packetgrid_grid
    PUBLIC packetgrid::core Eigen3::Eigen
    PRIVATE fmt::fmt packetgrid_warnings)
