add_library(packetgrid_report STATIC figures.cpp)
add_library(packetgrid::report ALIAS packetgrid_report)
target_link_libraries(packetgrid_report PUBLIC packetgrid::core PRIVATE packetgrid_warnings)
