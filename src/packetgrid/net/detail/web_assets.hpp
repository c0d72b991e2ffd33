// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the operator's dashboard (web/: our page, and uPlot from npm),
// embedded in the binary at build time (cmake/EmbedFiles.cmake) so that the server reads no
// file at run time, or read from a folder for development (--web-root).

#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace packetgrid::net::detail {

struct EmbeddedFile {
    std::string_view name;  ///< as served under /assets/ ("index.html" is also /)
    std::string_view bytes;
};

/// The files the build embedded (generated source).
std::span<const EmbeddedFile> embedded_web_files();

/// The Content-Type for a file by its extension.
std::string_view web_content_type(std::string_view name);

/// The file a request path names: "/" (with or without a query) is index.html,
/// "/assets/NAME" one of the embedded names or fields.json (the field description, made
/// when asked for: field_description.hpp); nothing else (no path reaches the file system but
/// those names).
std::optional<std::string_view> web_file_name(std::string_view path);

/// The file `name` (an embedded name): from `web_root` when it is set and holds the file,
/// read now (a page being edited; the library stays embedded), embedded otherwise. nullopt
/// if it is not an embedded name or cannot be read.
std::optional<std::string> web_file(std::string_view name, const std::filesystem::path& web_root);

/// The Content-Security-Policy of every reply: everything from the server itself, nothing
/// from anywhere else, no inline script, no framing.
inline constexpr std::string_view kContentSecurityPolicy =
    "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
    "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'";

}  // namespace packetgrid::net::detail
