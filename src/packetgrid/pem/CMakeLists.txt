packetgrid_module(pem
    SOURCES water_heater.cpp draw_profile.cpp step_sums.cpp fleet.cpp coordinator.cpp
            grant_cutoff.cpp
            fleet_vpp.cpp grid_battery.cpp
    PUBLIC packetgrid::core)
