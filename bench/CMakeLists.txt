# Google Benchmark programs; results and machine in docs/benchmarks.md.
add_executable(fleet_bench fleet_bench.cpp)
target_link_libraries(fleet_bench PRIVATE packetgrid::pem packetgrid::sim benchmark::benchmark
                      packetgrid_warnings)
add_executable(coordinator_bench coordinator_bench.cpp)
target_link_libraries(coordinator_bench PRIVATE packetgrid::pem benchmark::benchmark
                      packetgrid_warnings)
add_executable(grid_bench grid_bench.cpp)
target_link_libraries(grid_bench PRIVATE packetgrid::grid benchmark::benchmark packetgrid_warnings)
target_compile_definitions(grid_bench PRIVATE PACKETGRID_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_executable(mpc_bench mpc_bench.cpp)
target_link_libraries(mpc_bench PRIVATE packetgrid::control benchmark::benchmark packetgrid_warnings)
target_compile_definitions(mpc_bench PRIVATE PACKETGRID_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_executable(phasor_bench phasor_bench.cpp)
target_link_libraries(phasor_bench PRIVATE packetgrid::phasor benchmark::benchmark packetgrid_warnings)
target_compile_definitions(phasor_bench PRIVATE PACKETGRID_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The VPP server's load generator (a CLI, not Google Benchmark: it measures a server).
add_executable(vpp_load vpp_load.cpp)
target_link_libraries(vpp_load PRIVATE packetgrid::net Boost::headers Threads::Threads CLI11::CLI11 fmt::fmt packetgrid_warnings)
add_executable(protocol_bench protocol_bench.cpp)
target_link_libraries(protocol_bench PRIVATE packetgrid::net benchmark::benchmark packetgrid_warnings)
# The dashboard's live stream rate (a CLI: a server in-process and one viewer's stream).
add_executable(ui_stream_rate ui_stream_rate.cpp)
target_link_libraries(ui_stream_rate PRIVATE packetgrid::net nlohmann_json::nlohmann_json fmt::fmt
                      packetgrid_warnings)
