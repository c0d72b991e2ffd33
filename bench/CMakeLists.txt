# Google Benchmark programs; results and machine in docs/benchmarks.md.
foreach(name fleet_bench coordinator_bench)
    add_executable(${name} ${name}.cpp)
    target_link_libraries(${name} PRIVATE packetgrid::pem benchmark::benchmark packetgrid_warnings)
endforeach()
