add_library(packetgrid_pem STATIC water_heater.cpp battery.cpp draw_profile.cpp pem_policy.cpp
                                  fleet.cpp coordinator.cpp
                                  fleet_vpp.cpp grid_battery.cpp)
add_library(packetgrid::pem ALIAS packetgrid_pem)
target_link_libraries(packetgrid_pem PUBLIC packetgrid::core PRIVATE packetgrid_warnings)
