add_executable(packetgrid main.cpp net_commands.cpp hil_command.cpp credential_commands.cpp
                          supervisor.cpp throwaway_tls.cpp hil_figures.cpp tds_command.cpp
                          hil_broker.cpp)
target_link_libraries(packetgrid PRIVATE packetgrid::sim packetgrid::net packetgrid::hil packetgrid::control packetgrid::grid packetgrid::phasor packetgrid::report CLI11::CLI11 fmt::fmt
                                         packetgrid_warnings)
target_compile_definitions(packetgrid PRIVATE PACKETGRID_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
