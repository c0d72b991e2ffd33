# The HIL layout of a scenario (docs/protocol.md, "packetgrid hil"): which of its VPPs a VPP
# server runs and how, and the grid process's end (the engine's VPPs over the network). Above
# both net and sim, which know nothing of each other.
packetgrid_module(hil
    SOURCES server_layout.cpp grid_side.cpp broker_config.cpp
    PUBLIC packetgrid::net packetgrid::sim
    PRIVATE fmt::fmt nlohmann_json::nlohmann_json)
