# GoogleTest suites, one executable per module and kind (HELICS layout). CTest labels:
# `unit` (no subprocess, no socket; `ctest -L unit` runs in seconds) and `integration`
# (the real binary, real sockets, whole scenarios).
include(GoogleTest)

# Shared helpers: the source tree, the CLI, scratch folders, the shared test cases.
add_library(packetgrid_test_support STATIC support/test_support.cpp support/polling.cpp
            support/child_process.cpp support/closed_port.cpp)
target_include_directories(packetgrid_test_support PUBLIC support)
target_link_libraries(packetgrid_test_support PUBLIC GTest::gtest PRIVATE packetgrid_warnings)
target_compile_definitions(packetgrid_test_support PRIVATE
    PACKETGRID_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PACKETGRID_CLI="$<TARGET_FILE:packetgrid>")

function(packetgrid_test name)
    cmake_parse_arguments(T "" "LABEL" "SOURCES;LIBS" ${ARGN})
    add_executable(${name} ${T_SOURCES})
    target_link_libraries(${name} PRIVATE ${T_LIBS} packetgrid_test_support GTest::gtest_main
                                          packetgrid_warnings)
    target_compile_definitions(${name} PRIVATE PACKETGRID_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    # TIMEOUT bounds a hang (CTest's default is days): far above any test's time under the
    # sanitizers on two busy cores, far below CI's 90 minutes.
    gtest_discover_tests(${name} PROPERTIES LABELS ${T_LABEL} TIMEOUT 1500 DISCOVERY_TIMEOUT 60)
    if(T_LABEL STREQUAL "integration")
        add_dependencies(${name} packetgrid)
    endif()
endfunction()

packetgrid_test(core_tests LABEL unit
    SOURCES core/rng_test.cpp core/sim_time_test.cpp core/thread_pool_test.cpp
            core/options_test.cpp core/fields_test.cpp
    LIBS packetgrid::core)
packetgrid_test(pem_tests LABEL unit
    SOURCES pem/hazard_test.cpp pem/water_heater_test.cpp pem/battery_test.cpp
            pem/draw_profile_test.cpp pem/fleet_test.cpp pem/coordinator_test.cpp
            pem/grid_battery_test.cpp pem/fleet_report_test.cpp pem/step_sums_test.cpp
            pem/grant_cutoff_test.cpp pem/cohort_test.cpp pem/heat_pump_test.cpp
            pem/device_classes_test.cpp
    LIBS packetgrid::pem)
packetgrid_test(pem_fleet_tests LABEL integration SOURCES pem/cohort_fleet_test.cpp
    LIBS packetgrid::pem)
packetgrid_test(grid_tests LABEL unit
    SOURCES grid/matpower_reader_test.cpp grid/power_flow_test.cpp grid/dynamics_test.cpp
    LIBS packetgrid::grid)
packetgrid_test(grid_cli_tests LABEL integration SOURCES grid/case_synth_cli_test.cpp
    LIBS packetgrid::grid)
packetgrid_test(phasor_tests LABEL unit
    SOURCES phasor/psse_input_test.cpp phasor/transient_validation_test.cpp phasor/ac_grid_test.cpp
    LIBS packetgrid::phasor packetgrid::sim)
packetgrid_test(phasor_cli_tests LABEL integration SOURCES phasor/tds_cli_test.cpp
    LIBS packetgrid::sim nlohmann_json::nlohmann_json)
packetgrid_test(control_tests LABEL unit
    SOURCES control/agc_test.cpp control/qp_test.cpp control/mpc_test.cpp control/dc_opf_test.cpp
    LIBS packetgrid::control)
packetgrid_test(sim_tests LABEL unit
    SOURCES sim/scenario_test.cpp sim/scenario_keys_test.cpp sim/reference_signal_test.cpp
            sim/operator_command_test.cpp sim/vpp_metrics_test.cpp sim/csv_writer_test.cpp
            sim/vpp_port_test.cpp sim/engine_build_test.cpp sim/output_dir_test.cpp
    LIBS packetgrid::sim)
packetgrid_test(sim_integration_tests LABEL integration
    SOURCES sim/run_cli_test.cpp sim/paper_agc_test.cpp sim/operator_run_test.cpp
            sim/vpp_drivers_test.cpp
    LIBS packetgrid::sim packetgrid::report)
# The demo's suite as one CTest test: its fixture runs `packetgrid demo` (four runs, DC and
# AC, about 50 s) once for all its checks instead of once per discovered test.
add_executable(paper_demo_tests sim/paper_mpc_test.cpp)
target_link_libraries(paper_demo_tests PRIVATE packetgrid::sim packetgrid::report
                      packetgrid_test_support GTest::gtest_main packetgrid_warnings)
target_compile_definitions(paper_demo_tests PRIVATE PACKETGRID_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(paper_demo_tests packetgrid)
add_test(NAME PaperDemo.AllChecks COMMAND paper_demo_tests)
set_tests_properties(PaperDemo.AllChecks PROPERTIES LABELS integration)
# The report module's figures through gnuplot (a subprocess, hence not `unit`).
packetgrid_test(report_tests LABEL integration SOURCES report/report_test.cpp
    LIBS packetgrid::report packetgrid::sim)
packetgrid_test(docs_tests LABEL unit SOURCES docs/docs_test.cpp docs/layers_test.cpp
    LIBS packetgrid::core)
packetgrid_test(net_tests LABEL unit
    SOURCES net/protocol_test.cpp net/device_hub_test.cpp net/grid_link_test.cpp
            net/shard_protocol_test.cpp net/shard_reports_test.cpp net/sharded_hub_test.cpp
            net/ui_logins_test.cpp net/report_fields_test.cpp net/secret_files_test.cpp
            net/state_store_test.cpp
    LIBS packetgrid::net nlohmann_json::nlohmann_json)
packetgrid_test(net_integration_tests LABEL integration
    SOURCES net/vpp_server_test.cpp net/vpp_server_tls_test.cpp
            net/vpp_server_security_test.cpp net/vpp_server_state_test.cpp
            net/vpp_server_state_faults_test.cpp
            net/emulate_cli_test.cpp
            net/hil_cli_test.cpp net/nats_connection_test.cpp net/shard_cutoff_nats_test.cpp
            net/scale_out_cli_test.cpp net/dashboard_test.cpp net/host_names_test.cpp
            net/server_routes_test.cpp net/broker_auth_test.cpp net/enrollment_cli_test.cpp
            net/credential_files_cli_test.cpp
    LIBS packetgrid::net packetgrid::sim packetgrid::hil nlohmann_json::nlohmann_json)

# The install tree: `cmake --install` into a scratch prefix, then a tiny project outside the
# build uses find_package(packetgrid) and runs a fleet through the installed libraries.
add_test(NAME Install.FindPackageFromTheInstallTree
    COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
            -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/install/consumer
            -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install-test
            -DGENERATOR=${CMAKE_GENERATOR}
            -DPYTHON=$<$<BOOL:${PACKETGRID_BUILD_PYTHON}>:${Python_EXECUTABLE}>
            -DPYTHON_DIR=${PACKETGRID_PYTHON_INSTALL_DIR}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/install/run_install_test.cmake)
set_tests_properties(Install.FindPackageFromTheInstallTree PROPERTIES LABELS integration
    TIMEOUT 600)

# The Python front (python/, docs/python.md) with Debian's python3-pytest, against the CLI it
# must agree with. No test in it times anything (what parallel runs gain is measured by
# bench/python_bench.py), so it shares the machine with the other tests.
if(PACKETGRID_BUILD_PYTHON)
    set(packetgrid_pytest ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider)
    set(packetgrid_python_env "PYTHONPATH=${PROJECT_BINARY_DIR}/python"
        "PACKETGRID_CLI=$<TARGET_FILE:packetgrid>")
    add_test(NAME Python.Front COMMAND ${packetgrid_pytest} ${CMAKE_CURRENT_SOURCE_DIR}/python)
    set_tests_properties(Python.Front PROPERTIES LABELS integration
        TIMEOUT 900 ENVIRONMENT "${packetgrid_python_env}")
endif()

# The operator's dashboard in Debian's Chromium, driven by playwright-core from web/ (npm ci):
# a live `packetgrid hil` run of paper-mpc at 4x real time, about two and a half minutes.
find_program(PACKETGRID_NODE node REQUIRED)
add_test(NAME Browser.Dashboard
    COMMAND ${PACKETGRID_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/browser/dashboard_test.mjs)
set_tests_properties(Browser.Dashboard PROPERTIES LABELS integration TIMEOUT 600
    ENVIRONMENT "PACKETGRID_BIN=$<TARGET_FILE:packetgrid>")
