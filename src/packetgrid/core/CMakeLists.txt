add_library(packetgrid_core STATIC rng.cpp thread_pool.cpp)
add_library(packetgrid::core ALIAS packetgrid_core)
target_include_directories(packetgrid_core PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(packetgrid_core PUBLIC Threads::Threads PRIVATE packetgrid_warnings)
