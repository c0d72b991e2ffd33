# The networked layout (DESIGN.md section 8): the wire protocol, the VPP server's hub, the
# Beast server and client. Asio and Beast are included by asio.hpp only, in .cpp files.
add_library(packetgrid_net STATIC protocol.cpp flat_json.cpp grid_protocol.cpp device_hub.cpp vpp_server.cpp
    ws_client.cpp emulator.cpp grid_link.cpp bridge.cpp)
add_library(packetgrid::net ALIAS packetgrid_net)
target_link_libraries(packetgrid_net
    PUBLIC packetgrid::pem
    PRIVATE Boost::headers Threads::Threads nlohmann_json::nlohmann_json fmt::fmt packetgrid_warnings)
