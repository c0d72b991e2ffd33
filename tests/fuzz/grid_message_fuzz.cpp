// SPDX-License-Identifier: MIT
// The grid protocol (docs/protocol.md, "The grid side"): both directions' parsers and the
// bridge's quantizer take any bytes; a message read is encoded and read again the same.
#include <cstdint>
#include <string>
#include <string_view>

#include "fuzz_check.hpp"
#include "packetgrid/net/bridge.hpp"
#include "packetgrid/net/grid_protocol.hpp"

using namespace packetgrid::net;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    std::string why;
    GridMessage m;
    if (parse_grid_message(text, &m, &why)) {
        const std::string once = encode_grid_message(m);
        GridMessage back;
        PG_FUZZ_CHECK(parse_grid_message(once, &back, &why), "the encoder's text reads back");
        PG_FUZZ_CHECK(encode_grid_message(back) == once, "encoding is a fixed point");
    }
    GridServerMessage s;
    (void)parse_grid_server_message(text, &s, &why);
    const std::string q = quantize_grid_message(text, 0.01);
    PG_FUZZ_CHECK(parse_grid_message(q, &m, &why) || !parse_grid_message(text, &m, &why),
                  "quantizing keeps a message readable");
    return 0;
}
