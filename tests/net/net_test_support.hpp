// SPDX-License-Identifier: MIT
#pragma once
// What the network tests share: credentials for test devices and principals, and a device
// client that speaks frames.

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "packetgrid/net/credentials.hpp"
#include "packetgrid/net/protocol.hpp"
#include "packetgrid/net/ws_client.hpp"

namespace packetgrid::net::testing {

// Every socket operation's deadline: it only bounds a hang (a pass takes milliseconds), so
// it is generous enough for a machine busy with other work.
constexpr double kTimeout = 30.0;

/// Device d's test credential.
inline std::string device_token(std::uint32_t d) {
    return "dev-" + std::to_string(d);
}

/// Devices 0..count-1 of `vpp` with device_token(d); "op" an operator, "view" a viewer and
/// "grid" the grid link.
inline Credentials test_credentials(std::uint32_t count = 200, const std::string& vpp = "pem") {
    Credentials c;
    for (std::uint32_t d = 0; d < count; ++d)
        c.add_device(vpp, d, SecretHash::of(device_token(d)), false);
    c.add_principal_token("operator", Role::kOperator, "op");
    c.add_principal_token("viewer", Role::kViewer, "view");
    c.add_principal_token("grid", Role::kGrid, "grid");
    return c;
}

inline std::shared_ptr<const Credentials> shared_test_credentials(std::uint32_t count = 200) {
    return std::make_shared<const Credentials>(test_credentials(count));
}

/// A 5 kW battery's hello with its own credential.
inline Hello battery_hello(std::uint32_t d) {
    return Hello{d, DeviceKind::kBattery, 5.0, 0.0, "", device_token(d)};
}

/// A device connection that sends frames and parses the replies.
struct DeviceClient {
    WsClient ws;
    explicit DeviceClient(std::uint16_t port) {
        ws.connect("127.0.0.1", port, "/ws/device", kTimeout);
    }
    DeviceClient(const Endpoint& server) { ws.connect(server, "/ws/device", kTimeout); }
    std::vector<ServerMessage> ask(const std::vector<DeviceMessage>& m, bool batch = false) {
        ws.send(encode_device_frame(m, batch), kTimeout);
        const auto text = ws.receive(kTimeout);
        std::vector<ServerMessage> out;
        std::string why;
        EXPECT_TRUE(text.has_value());
        if (text) {
            EXPECT_TRUE(parse_server_frame(*text, out, &why)) << why << ": " << *text;
        }
        return out;
    }
    std::vector<ServerMessage> ask_raw(const std::string& text) {
        ws.send(text, kTimeout);
        const auto reply = ws.receive(kTimeout);
        std::vector<ServerMessage> out;
        std::string why;
        if (reply) parse_server_frame(*reply, out, &why);
        return out;
    }
};

inline ErrorCode error_of(const std::vector<ServerMessage>& r) {
    EXPECT_EQ(r.size(), 1u);
    const auto* e = r.empty() ? nullptr : std::get_if<ProtocolError>(&r.front());
    EXPECT_NE(e, nullptr);
    return e ? e->code : ErrorCode::kBadMessage;
}

}  // namespace packetgrid::net::testing
