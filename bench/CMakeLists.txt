# Google Benchmark programs; results and machine in docs/benchmarks.md.
foreach(name fleet_bench coordinator_bench)
    add_executable(${name} ${name}.cpp)
    target_link_libraries(${name} PRIVATE packetgrid::pem benchmark::benchmark packetgrid_warnings)
endforeach()
add_executable(grid_bench grid_bench.cpp)
target_link_libraries(grid_bench PRIVATE packetgrid::grid benchmark::benchmark packetgrid_warnings)
target_compile_definitions(grid_bench PRIVATE PACKETGRID_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_executable(mpc_bench mpc_bench.cpp)
target_link_libraries(mpc_bench PRIVATE packetgrid::control benchmark::benchmark packetgrid_warnings)
target_compile_definitions(mpc_bench PRIVATE PACKETGRID_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The VPP server's load generator (a CLI, not Google Benchmark: it measures a server).
add_executable(vpp_load vpp_load.cpp)
target_link_libraries(vpp_load PRIVATE packetgrid::net Boost::headers Threads::Threads CLI11::CLI11 fmt::fmt packetgrid_warnings)
