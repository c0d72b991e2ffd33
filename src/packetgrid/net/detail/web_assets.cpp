// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/web_assets.hpp"

#include <fstream>
#include <sstream>

#include "packetgrid/net/detail/field_description.hpp"

namespace packetgrid::net::detail {

namespace {
// Made from the code's field lists when asked for, not embedded: never a copy of them.
constexpr std::string_view kFieldDescription = "fields.json";
}  // namespace

std::string_view web_content_type(std::string_view name) {
    if (name.ends_with(".html")) return "text/html; charset=utf-8";
    if (name.ends_with(".json")) return "application/json";
    if (name.ends_with(".js")) return "text/javascript; charset=utf-8";
    if (name.ends_with(".css")) return "text/css; charset=utf-8";
    return "application/octet-stream";
}

std::optional<std::string_view> web_file_name(std::string_view path) {
    constexpr std::string_view kAssets = "/assets/";
    path = path.substr(0, path.find('?'));
    const std::string_view name = path == "/"                 ? std::string_view("index.html")
                                  : path.starts_with(kAssets) ? path.substr(kAssets.size())
                                                              : std::string_view();
    if (name == kFieldDescription) return kFieldDescription;
    for (const EmbeddedFile& f : embedded_web_files())
        if (f.name == name) return f.name;
    return std::nullopt;
}

std::optional<std::string> web_file(std::string_view name, const std::filesystem::path& web_root) {
    if (name == kFieldDescription) return field_description_json();
    for (const EmbeddedFile& f : embedded_web_files()) {
        if (f.name != name) continue;
        std::error_code ec;
        if (web_root.empty() || !std::filesystem::is_regular_file(web_root / f.name, ec))
            return std::string(f.bytes);
        std::ifstream in(web_root / f.name, std::ios::binary);
        std::ostringstream text;
        text << in.rdbuf();
        if (!in && !in.eof()) return std::nullopt;
        return text.str();
    }
    return std::nullopt;
}

}  // namespace packetgrid::net::detail
