// SPDX-License-Identifier: MIT
#pragma once
// Files that hold secrets (device tokens, an operator's or a viewer's token, the credential
// file): read only when no other user of the host could have read or replaced them, and
// written as a new file only this user may read (docs/security.md).

#include <filesystem>
#include <string>
#include <string_view>

namespace packetgrid::net {

/// Throws core::IoError naming `file` and `what` ("the token file") unless it is a regular
/// file, reached without a symbolic link as its last part, owned by this process's user,
/// and without any permission for group or others (mode 0600 or 0400). A file that others
/// can read has leaked its secrets; one they can write, or own, may hold theirs.
void check_secret_file(const std::filesystem::path& file, std::string_view what);

/// The whole text of a secret file, checked as check_secret_file checks it (on the file
/// opened, so that it cannot be swapped between the check and the read).
std::string read_secret_file(const std::filesystem::path& file, std::string_view what);

/// Writes `text` to `file` as a new file of mode 0600 that replaces any file there in one
/// rename: an old file's mode and owner are never kept, and a reader never sees half of
/// the text. Throws core::IoError naming the file, leaving no temporary file behind.
void write_secret_file(const std::filesystem::path& file,
                       std::string_view text,
                       std::string_view what);

}  // namespace packetgrid::net
