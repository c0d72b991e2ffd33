// SPDX-License-Identifier: MIT
#include "packetgrid/net/endpoint.hpp"

#include <fmt/format.h>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::net {

std::string Endpoint::url(const char* plain_scheme) const {
    const std::string scheme = plain_scheme;
    return fmt::format("{}{}://{}:{}", scheme, tls ? "s" : "", host, port);
}

Endpoint parse_endpoint(const std::string& text) {
    Endpoint e;
    std::string rest = text;
    for (const auto& [scheme, tls] : {std::pair{"wss://", true}, std::pair{"https://", true},
                                      std::pair{"ws://", false}, std::pair{"http://", false}})
        if (rest.rfind(scheme, 0) == 0) {
            e.tls = tls;
            rest = rest.substr(std::string(scheme).size());
            break;
        }
    const auto colon = rest.rfind(':');
    int port = 0;
    std::size_t used = 0;
    try {
        if (colon != std::string::npos) port = std::stoi(rest.substr(colon + 1), &used);
    } catch (const std::exception&) {
        port = 0;
    }
    if (colon == std::string::npos || colon == 0 || used != rest.size() - colon - 1 || port <= 0 ||
        port > 65535)
        throw core::ConfigError(
            fmt::format("'{}' must be [ws://|wss://|http://|https://]host:port", text));
    e.host = rest.substr(0, colon);
    e.port = static_cast<std::uint16_t>(port);
    return e;
}

}  // namespace packetgrid::net
