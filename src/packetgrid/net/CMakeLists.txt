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
    SOURCES protocol.cpp grid_protocol.cpp device_hub.cpp vpp_server.cpp ws_client.cpp
            emulator.cpp grid_link.cpp bridge.cpp layout.cpp credentials.cpp endpoint.cpp
            detail/flat_json.cpp detail/sqlite.cpp detail/tls.cpp detail/state_store.cpp
            detail/operator_api.cpp detail/server_core.cpp detail/hub_registry.cpp
            detail/lockstep_policy.cpp detail/aggregator_policy.cpp detail/server_broker.cpp
            nats_connection.cpp shard_protocol.cpp shard_reports.cpp mqtt_client.cpp
            detail/ui_feed.cpp detail/ui_logins.cpp
            detail/web_assets.cpp ${web_assets}
    PUBLIC packetgrid::pem packetgrid::sim
    PRIVATE Boost::headers Threads::Threads nlohmann_json::nlohmann_json fmt::fmt
            OpenSSL::SSL OpenSSL::Crypto SQLite::SQLite3 PkgConfig::NATS PkgConfig::MOSQUITTO)
