// SPDX-License-Identifier: MIT
// The device frame parser, as the server meets it (docs/protocol.md): any bytes give items
// or errors, never a crash; every message read back is encoded and read again to the same
// message (the encoding is a fixed point), single and batched.
#include <cstdint>
#include <string>
#include <string_view>

#include "fuzz_check.hpp"
#include "packetgrid/net/protocol.hpp"

using namespace packetgrid::net;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    const ParsedFrame frame = parse_device_frame(text, 20000);
    PG_FUZZ_CHECK(frame.batch || frame.items.size() == 1, "a single frame is one item");
    std::vector<DeviceMessage> messages;
    for (const auto& item : frame.items)
        if (const auto* m = std::get_if<DeviceMessage>(&item)) messages.push_back(*m);
    if (messages.empty()) return 0;
    for (const bool batch : {false, true}) {
        const std::vector<DeviceMessage> sent =
            batch ? messages : std::vector<DeviceMessage>{messages.front()};
        const std::string once = encode_device_frame(sent, batch);
        const ParsedFrame back = parse_device_frame(once, 20000);
        std::vector<DeviceMessage> again;
        for (const auto& item : back.items) {
            PG_FUZZ_CHECK(std::holds_alternative<DeviceMessage>(item),
                          "what the encoder writes, the parser reads");
            again.push_back(std::get<DeviceMessage>(item));
        }
        PG_FUZZ_CHECK(encode_device_frame(again, batch) == once, "encoding is a fixed point");
    }
    return 0;
}
