# The networked layout (docs/protocol.md, docs/security.md): the wire protocol, the VPP
# server's hub, the Beast server and clients (plain and TLS), credentials, the durable state,
# the emulator, the grid side and the bridge; the NATS connection of the sharded layout
# (docs/scale-out.md). Asio and Beast are included by detail/asio.hpp
# (and detail/tls.hpp) only, in .cpp files.
# The operator's dashboard (docs/dashboard.md): our page and uPlot (npm, web/package.json),
# embedded into a generated source so that the server reads no file at run time.
set(web ${PROJECT_SOURCE_DIR}/web)
set(web_names index.html dashboard.js timeseries.js charts.js dashboard.css uPlot.iife.min.js
    uPlot.min.css)
set(web_files ${web}/index.html ${web}/dashboard.js ${web}/timeseries.js ${web}/charts.js
    ${web}/dashboard.css
    ${web}/node_modules/uplot/dist/uPlot.iife.min.js ${web}/node_modules/uplot/dist/uPlot.min.css)
foreach(f IN LISTS web_files)
    if(NOT EXISTS ${f})
        message(FATAL_ERROR "${f} is missing: tools/install-deps.sh installs it (npm ci in web/)")
    endif()
endforeach()
set(web_assets ${PROJECT_BINARY_DIR}/generated/packetgrid_web_assets.cpp)
string(REPLACE ";" "|" web_names_arg "${web_names}")
string(REPLACE ";" "|" web_files_arg "${web_files}")
add_custom_command(OUTPUT ${web_assets}
    COMMAND ${CMAKE_COMMAND} -DOUT=${web_assets} -DNAMES=${web_names_arg} -DFILES=${web_files_arg}
            -P ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
    DEPENDS ${web_files} ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
    COMMENT "Embedding the dashboard (web/)" VERBATIM)
packetgrid_module(net
    SOURCES protocol.cpp grid_protocol.cpp credentials.cpp secret_file.cpp endpoint.cpp loopback_ports.cpp
            # the hubs: one VPP as a server runs it, without the network
            hub_options.cpp device_hub_base.cpp online_hub.cpp lockstep_hub.cpp shard_hub.cpp
            aggregator_hub.cpp
            detail/hub_registry.cpp detail/device_intake.cpp detail/online_policy.cpp
            detail/lockstep_policy.cpp detail/shard_steps.cpp detail/aggregator_policy.cpp
            # the server: a listener and its channels
            vpp_server.cpp detail/server_core.cpp detail/served_hubs.cpp detail/listener.cpp
            detail/device_channel.cpp detail/grid_channel.cpp detail/api_channel.cpp
            detail/ui_channel.cpp detail/broker_channel.cpp detail/server_status.cpp
            detail/durable_ledger.cpp detail/operator_api.cpp detail/state_store.cpp
            detail/state_lock.cpp
            detail/sqlite.cpp detail/ui_feed.cpp detail/ui_logins.cpp detail/web_assets.cpp
            detail/flat_json.cpp detail/field_description.cpp ${web_assets}
            # clients and transports
            ws_client.cpp detail/connector.cpp detail/tls.cpp device_transport.cpp
            mqtt_client.cpp emulator.cpp grid_link.cpp bridge.cpp
            # the sharded VPP's coordination plane
            nats_connection.cpp broker_subjects.cpp shard_protocol.cpp shard_reports.cpp
    PUBLIC packetgrid::pem
    PRIVATE Boost::headers Threads::Threads nlohmann_json::nlohmann_json fmt::fmt
            OpenSSL::SSL OpenSSL::Crypto SQLite::SQLite3 PkgConfig::NATS PkgConfig::MOSQUITTO)
