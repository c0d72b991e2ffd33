// SPDX-License-Identifier: MIT
#pragma once
// The one place that includes Asio and Beast (private to the net module).
//
// <utility> first: Boost 1.74's Asio uses std::exchange without including it, which fails
// under C++20 (docs/design.md, "Code").
// clang-format off
#include <utility>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
// clang-format on

namespace packetgrid::net {
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = boost::beast::http;
namespace websocket = boost::beast::websocket;
using tcp = boost::asio::ip::tcp;
}  // namespace packetgrid::net
