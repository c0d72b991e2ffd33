# Installs the build into a scratch prefix, then configures, builds and runs the consumer
# project against it with find_package(packetgrid). Run by CTest with -P.
file(REMOVE_RECURSE ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)
function(step)
    execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
    if(NOT rc EQUAL 0)
        message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
    endif()
endfunction()
step(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
# Only public headers: no module's detail/ folder is installed.
file(GLOB_RECURSE private ${prefix}/include/*/detail/*)
if(private)
    message(FATAL_ERROR "private headers installed: ${private}")
endif()
step(${CMAKE_COMMAND} -S ${CONSUMER_DIR} -B ${WORK_DIR}/build -G ${GENERATOR}
     -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_BUILD_TYPE=Release)
step(${CMAKE_COMMAND} --build ${WORK_DIR}/build)
execute_process(COMMAND ${WORK_DIR}/build/consumer RESULT_VARIABLE rc OUTPUT_VARIABLE out)
if(NOT rc EQUAL 0 OR NOT out MATCHES "ok")
    message(FATAL_ERROR "the consumer failed (${rc}): ${out}")
endif()
message(STATUS "${out}")
# The Python package from the install tree, when the build has the Python front.
if(PYTHON)
    execute_process(COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${prefix}/${PYTHON_DIR}
            ${PYTHON} -c "import packetgrid, pathlib; f = packetgrid.Fleet({'burn_in_h': 0.5, 'devices': [{'type': 'water_heater', 'count': 100}]}, seed=3); r = f.step(0.0); assert pathlib.Path(packetgrid.__file__).is_relative_to('${prefix}'); print('python ok', r.devices_on >= 0)"
        RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
    if(NOT rc EQUAL 0 OR NOT out MATCHES "python ok True")
        message(FATAL_ERROR "the installed Python package failed (${rc}): ${out}\n${err}")
    endif()
    message(STATUS "${out}")
endif()
