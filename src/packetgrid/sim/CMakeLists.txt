add_library(packetgrid_sim STATIC scenario.cpp toml_fields.cpp reference_signal.cpp output_dir.cpp
                                  csv_writer.cpp csv_reader.cpp vpp_metrics.cpp grid_metrics.cpp engine.cpp
                                  operator_command.cpp)
add_library(packetgrid::sim ALIAS packetgrid_sim)
target_link_libraries(packetgrid_sim
    PUBLIC packetgrid::pem packetgrid::control nlohmann_json::nlohmann_json tomlplusplus::tomlplusplus
    PRIVATE fmt::fmt packetgrid_warnings)
