# libFuzzer targets (clang only; configure with -DPACKETGRID_FUZZ=ON, see tools/fuzz.sh).
# Each links the module it fuzzes; the seed corpora are in corpus/<target>/.
function(packetgrid_fuzzer name)
    cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
    add_executable(${name} ${F_SOURCES})
    target_link_libraries(${name} PRIVATE ${F_LIBS} packetgrid_warnings)
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

packetgrid_fuzzer(device_frame_fuzz SOURCES device_frame_fuzz.cpp LIBS packetgrid::net)
packetgrid_fuzzer(device_flat_fuzz SOURCES device_flat_fuzz.cpp LIBS packetgrid::net)
packetgrid_fuzzer(grid_message_fuzz SOURCES grid_message_fuzz.cpp LIBS packetgrid::net)
packetgrid_fuzzer(operator_api_fuzz SOURCES operator_api_fuzz.cpp LIBS packetgrid::net packetgrid::sim)
packetgrid_fuzzer(scenario_fuzz SOURCES scenario_fuzz.cpp LIBS packetgrid::sim)
packetgrid_fuzzer(matpower_fuzz SOURCES matpower_fuzz.cpp LIBS packetgrid::grid)
packetgrid_fuzzer(psse_fuzz SOURCES psse_fuzz.cpp LIBS packetgrid::phasor)
packetgrid_fuzzer(shard_message_fuzz SOURCES shard_message_fuzz.cpp LIBS packetgrid::net)
