packetgrid_module(report SOURCES figures.cpp run_figures.cpp
    PUBLIC packetgrid::core packetgrid::sim nlohmann_json::nlohmann_json PRIVATE fmt::fmt)
