add_executable(packetgrid main.cpp)
target_link_libraries(packetgrid PRIVATE packetgrid::sim packetgrid::grid packetgrid::report CLI11::CLI11 fmt::fmt
                                         packetgrid_warnings)
