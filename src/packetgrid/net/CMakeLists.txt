# The networked layout (docs/protocol.md): the wire protocol, the VPP server's hub, the Beast
# server and client, the emulator, the grid side and the bridge. Asio and Beast are included
# by detail/asio.hpp only, in .cpp files.
packetgrid_module(net
    SOURCES protocol.cpp grid_protocol.cpp device_hub.cpp vpp_server.cpp ws_client.cpp
            emulator.cpp grid_link.cpp bridge.cpp layout.cpp detail/flat_json.cpp
    PUBLIC packetgrid::pem packetgrid::sim
    PRIVATE Boost::headers Threads::Threads nlohmann_json::nlohmann_json fmt::fmt)
