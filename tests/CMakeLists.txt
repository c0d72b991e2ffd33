# One GoogleTest executable per module (HELICS layout); CTest labels unit / integration.
include(GoogleTest)

function(packetgrid_test module)
    cmake_parse_arguments(T "" "LABEL" "SOURCES;LIBS" ${ARGN})
    add_executable(${module}_tests ${T_SOURCES})
    target_link_libraries(${module}_tests PRIVATE ${T_LIBS} GTest::gtest_main packetgrid_warnings)
    target_compile_definitions(${module}_tests PRIVATE
        PACKETGRID_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
        PACKETGRID_CLI="$<TARGET_FILE:packetgrid>")
    gtest_discover_tests(${module}_tests PROPERTIES LABELS ${T_LABEL} DISCOVERY_TIMEOUT 60)
endfunction()

packetgrid_test(core LABEL unit
    SOURCES core/rng_test.cpp core/sim_time_test.cpp core/thread_pool_test.cpp core/options_test.cpp
    LIBS packetgrid::core)
packetgrid_test(pem LABEL unit
    SOURCES pem/hazard_test.cpp pem/water_heater_test.cpp pem/battery_test.cpp
            pem/draw_profile_test.cpp pem/fleet_test.cpp pem/coordinator_test.cpp
    LIBS packetgrid::pem)
packetgrid_test(sim LABEL integration
    SOURCES sim/scenario_test.cpp sim/reference_signal_test.cpp sim/run_cli_test.cpp
            sim/paper_agc_test.cpp sim/paper_mpc_test.cpp sim/operator_command_test.cpp
    LIBS packetgrid::sim packetgrid::report)
add_dependencies(sim_tests packetgrid)
packetgrid_test(grid LABEL unit
    SOURCES grid/matpower_reader_test.cpp grid/power_flow_test.cpp grid/dynamics_test.cpp
    LIBS packetgrid::grid)
packetgrid_test(control LABEL unit
    SOURCES control/agc_test.cpp control/qp_test.cpp control/mpc_test.cpp control/dc_opf_test.cpp
    LIBS packetgrid::control)
packetgrid_test(net LABEL integration
    SOURCES net/protocol_test.cpp net/device_hub_test.cpp net/vpp_server_test.cpp
            net/emulate_cli_test.cpp net/hil_cli_test.cpp
    LIBS packetgrid::net nlohmann_json::nlohmann_json)
add_dependencies(net_tests packetgrid)
