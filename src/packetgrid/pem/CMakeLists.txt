packetgrid_module(pem
    SOURCES water_heater.cpp heat_pump.cpp ev_charger.cpp draw_profile.cpp step_sums.cpp
            fleet_options.cpp fleet.cpp fleet_devices.cpp detail/device_step.cpp
            detail/heat_pump_fleet.cpp detail/ev_fleet.cpp
            coordinator.cpp
            grant_cutoff.cpp
            fleet_vpp.cpp grid_battery.cpp
    PUBLIC packetgrid::core)
