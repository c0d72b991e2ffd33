packetgrid_module(sim
    SOURCES scenario.cpp scenario_keys.cpp output_tables.cpp reference_signal.cpp output_dir.cpp csv_writer.cpp
            csv_reader.cpp vpp_metrics.cpp class_metrics.cpp grid_metrics.cpp engine.cpp
            operator_command.cpp
            pacer.cpp
            detail/toml_fields.cpp detail/vpp_port.cpp detail/agc_loop.cpp detail/mpc_loop.cpp
            detail/events.cpp detail/timeseries.cpp
    PUBLIC packetgrid::pem packetgrid::control nlohmann_json::nlohmann_json
    PRIVATE packetgrid::phasor tomlplusplus::tomlplusplus fmt::fmt)
