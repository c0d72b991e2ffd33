# The networked layout (docs/protocol.md, docs/security.md): the wire protocol, the VPP
# server's hub, the Beast server and clients (plain and TLS), credentials, the durable state,
# the emulator, the grid side and the bridge; the NATS connection of the sharded layout
# (docs/scale-out.md). Asio and Beast are included by detail/asio.hpp
# (and detail/tls.hpp) only, in .cpp files.
packetgrid_module(net
    SOURCES protocol.cpp grid_protocol.cpp device_hub.cpp vpp_server.cpp ws_client.cpp
            emulator.cpp grid_link.cpp bridge.cpp layout.cpp credentials.cpp endpoint.cpp
            detail/flat_json.cpp detail/sqlite.cpp detail/tls.cpp detail/state_store.cpp
            detail/operator_api.cpp detail/server_core.cpp detail/hub_registry.cpp
            detail/lockstep_policy.cpp detail/aggregator_policy.cpp detail/server_broker.cpp
            nats_connection.cpp shard_protocol.cpp shard_reports.cpp mqtt_client.cpp
    PUBLIC packetgrid::pem packetgrid::sim
    PRIVATE Boost::headers Threads::Threads nlohmann_json::nlohmann_json fmt::fmt
            OpenSSL::SSL OpenSSL::Crypto SQLite::SQLite3 PkgConfig::NATS PkgConfig::MOSQUITTO)
