# Google Benchmark programs; results and machine in docs/benchmarks.md.
foreach(name fleet_bench coordinator_bench)
    add_executable(${name} ${name}.cpp)
    target_link_libraries(${name} PRIVATE packetgrid::pem benchmark::benchmark packetgrid_warnings)
endforeach()
add_executable(grid_bench grid_bench.cpp)
target_link_libraries(grid_bench PRIVATE packetgrid::grid benchmark::benchmark packetgrid_warnings)
target_compile_definitions(grid_bench PRIVATE PACKETGRID_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
