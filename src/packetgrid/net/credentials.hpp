// SPDX-License-Identifier: MIT
#pragma once
// Who may talk to the VPP server (docs/security.md): every device with its own credential,
// operators with a role, and the grid link with its own.
//
// A credential is a 128-bit random token, shown once when it is made and kept only as a
// salted SHA-256 hash: a stolen credential file lets nobody speak for a device or an
// operator (an HMAC scheme would need the server to hold a key that mints every token).
// Tokens are random, so one fast hash suffices (a slow password hash guards low-entropy
// secrets); hashes are compared in constant time.

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "packetgrid/core/fields.hpp"
#include "packetgrid/net/protocol.hpp"

namespace packetgrid::net {

/// What a principal may do: a viewer reads the state; an operator also sets references and
/// sends control commands; the grid link speaks /ws/grid.
enum class Role { kViewer, kOperator, kGrid };
inline constexpr std::pair<Role, const char*> kRoleNames[] = {
    {Role::kViewer, "viewer"}, {Role::kOperator, "operator"}, {Role::kGrid, "grid"}};
inline const char* to_string(Role r) {
    return core::enum_name<Role>(kRoleNames, r);
}

/// 128 bits from the operating system (getrandom), as 32 hexadecimal characters.
std::string random_token();

/// What a device was enrolled as: its hello may claim its kind and at most its rating and
/// capacity (a hostile probe's finding: enrolled ids that had not yet connected said hello
/// as 10,000 kW batteries, and the VPP counted 100 MW). A device enrolled without one may
/// claim what the protocol allows, once: its first hello fixes it.
struct DeviceEnrollment {
    DeviceKind kind = DeviceKind::kWaterHeater;
    double rating_kw = 0.0;  ///< packet power, at most
    double e_cap_j = 0.0;    ///< stored energy at the band ceiling, at most
    /// Whether a hello's claim is within this (a relative 1e-9 for the decimal round trip).
    bool admits(const Hello& h) const;
};

/// A secret kept as a salted SHA-256 hash.
struct SecretHash {
    std::array<std::uint8_t, 16> salt{};
    std::array<std::uint8_t, 32> hash{};
    static SecretHash of(const std::string& secret);
    /// Constant-time in the secret's content.
    bool matches(const std::string& secret) const;
};

/// The credentials a server checks against, in memory; immutable once built (a server
/// swaps in a new one when the credential file changes).
class Credentials {
  public:
    enum class DeviceCheck { kOk, kUnknown, kWrongToken, kRevoked };

    void add_device(const std::string& vpp,
                    std::uint32_t id,
                    const SecretHash& h,
                    bool revoked,
                    std::optional<DeviceEnrollment> enrolled = std::nullopt);
    void add_principal(const std::string& name, Role role, const SecretHash& h, bool revoked);
    /// A principal from a token given at start-up (options or the environment).
    void add_principal_token(const std::string& name, Role role, const std::string& token);
    /// Adds every device and principal of `other`.
    void merge(const Credentials& other);

    DeviceCheck check_device(const std::string& vpp,
                             std::uint32_t id,
                             const std::string& token) const;
    bool device_revoked(const std::string& vpp, std::uint32_t id) const;
    /// What the device was enrolled as, if its enrollment says.
    std::optional<DeviceEnrollment> enrollment(const std::string& vpp, std::uint32_t id) const;
    /// The role of the (unrevoked) principal holding `token`, if any.
    std::optional<Role> role_of(const std::string& token) const;
    bool has_principal_with(Role role) const;

    /// Any device token is accepted (loopback testing only; the server refuses it on other
    /// addresses).
    bool open_devices = false;

  private:
    struct DeviceEntry {
        SecretHash hash;
        bool revoked = false;
        std::optional<DeviceEnrollment> enrolled;
    };
    struct Principal {
        std::string name;
        Role role = Role::kViewer;
        SecretHash hash;
        bool revoked = false;
    };
    std::unordered_map<std::string, std::unordered_map<std::uint32_t, DeviceEntry>> devices_;
    std::vector<Principal> principals_;
};

/// One device's row as `devices list` shows it (never its token or hash).
struct DeviceCredentialRow {
    std::string vpp;
    std::uint32_t id = 0;
    bool revoked = false;
    std::optional<DeviceEnrollment> enrolled;
    std::string created;  ///< UTC, ISO 8601
};
struct PrincipalRow {
    std::string name;
    Role role = Role::kViewer;
    bool revoked = false;
    std::string created;
};

/// The credential file: SQLite, managed by `packetgrid devices` and `packetgrid operators`,
/// read by `vpp-server --db`. Created with mode 0600; an existing one is refused
/// (core::IoError) unless check_secret_file passes it (this user's, 0600).
class CredentialStore {
  public:
    explicit CredentialStore(const std::filesystem::path& file);
    ~CredentialStore();
    CredentialStore(const CredentialStore&) = delete;
    CredentialStore& operator=(const CredentialStore&) = delete;

    /// New credentials for devices first..last of `vpp` (replacing any: rotation), in one
    /// transaction; returns (id, token) pairs, the only time the tokens exist. `enrolled`
    /// (if given) says what each device is.
    std::vector<std::pair<std::uint32_t, std::string>> add_devices(
        const std::string& vpp,
        std::uint32_t first,
        std::uint32_t last,
        const std::function<std::optional<DeviceEnrollment>(std::uint32_t)>& enrolled = {});
    /// Marks devices first..last revoked; returns how many there were.
    std::int64_t revoke_devices(const std::string& vpp, std::uint32_t first, std::uint32_t last);
    std::vector<DeviceCredentialRow> list_devices(const std::string& vpp) const;

    /// A new credential for principal `name` (replacing any); returns its token.
    std::string add_principal(const std::string& name, Role role);
    bool revoke_principal(const std::string& name);
    std::vector<PrincipalRow> list_principals() const;

    Credentials load() const;
    /// Changes whenever another process has written the file since the last call.
    std::int64_t version() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

/// The environment variables that carry principals' tokens to a process (never its command
/// line, which every user of the host can read): PACKETGRID_OPERATOR_TOKEN,
/// PACKETGRID_VIEWER_TOKEN, PACKETGRID_GRID_TOKEN.
inline constexpr std::pair<Role, const char*> kTokenVariables[] = {
    {Role::kOperator, "PACKETGRID_OPERATOR_TOKEN"},
    {Role::kViewer, "PACKETGRID_VIEWER_TOKEN"},
    {Role::kGrid, "PACKETGRID_GRID_TOKEN"}};
/// The principals whose tokens are in this process's environment.
Credentials principals_from_environment();
/// The token of `role` in the environment, "" if none.
std::string token_from_environment(Role role);

/// Device tokens as a file: one "id token" line per device (what `devices add --tokens-out`
/// writes as a new file of mode 0600, replacing any, and `emulate --tokens` reads as a
/// secret file: this user's and 0600, secret_file.hpp). Throws core::IoError naming the
/// file, or the line.
void write_token_file(const std::filesystem::path& file,
                      const std::vector<std::pair<std::uint32_t, std::string>>& tokens);
std::unordered_map<std::uint32_t, std::string> read_token_file(const std::filesystem::path& file);

}  // namespace packetgrid::net
