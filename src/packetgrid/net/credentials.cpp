// SPDX-License-Identifier: MIT
#include "packetgrid/net/credentials.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <sstream>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/detail/sqlite.hpp"
#include "packetgrid/net/secret_file.hpp"

namespace packetgrid::net {

namespace {

void os_random(std::uint8_t* out, std::size_t n) {
    std::size_t got = 0;
    while (got < n) {
        const ssize_t r = getrandom(out + got, n - got, 0);
        if (r < 0) throw core::IoError("getrandom failed");
        got += static_cast<std::size_t>(r);
    }
}

std::array<std::uint8_t, 32> sha256(const std::array<std::uint8_t, 16>& salt,
                                    const std::string& secret) {
    std::array<std::uint8_t, 32> out{};
    EVP_MD_CTX* ctx = EVP_MD_CTX_new();
    unsigned int len = 0;
    const bool ok = ctx != nullptr && EVP_DigestInit_ex(ctx, EVP_sha256(), nullptr) == 1 &&
                    EVP_DigestUpdate(ctx, salt.data(), salt.size()) == 1 &&
                    EVP_DigestUpdate(ctx, secret.data(), secret.size()) == 1 &&
                    EVP_DigestFinal_ex(ctx, out.data(), &len) == 1;
    EVP_MD_CTX_free(ctx);
    if (!ok) throw core::Error("SHA-256 failed");
    return out;
}

std::string utc_now() {
    const std::time_t t = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&t, &tm);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
    return buf;
}

template <std::size_t N>
std::array<std::uint8_t, N> to_array(const std::vector<std::uint8_t>& v) {
    std::array<std::uint8_t, N> a{};
    if (v.size() == N) std::copy(v.begin(), v.end(), a.begin());
    return a;
}

// Columns kind, rating_kw, e_cap_j from `first` on: the enrollment the file records, if any.
// One that is not valid (a kind the protocol lacks, a bound not finite and positive) admits
// no hello at all rather than any: a damaged record must not lift the bound.
std::optional<DeviceEnrollment> enrollment_at(const detail::SqliteStatement& s, int first) {
    if (s.is_null(first)) return std::nullopt;
    const std::int64_t kind = s.integer(first);
    DeviceEnrollment e{DeviceKind::kWaterHeater, s.real(first + 1), s.real(first + 2)};
    if (kind < 0 || kind >= kDeviceKindCount ||
        !(e.rating_kw >= kMinRatingKw && e.rating_kw <= kMaxRatingKw) ||
        !(e.e_cap_j >= 0.0 && e.e_cap_j <= kMaxEnergyCapJ))
        return DeviceEnrollment{DeviceKind::kWaterHeater, 0.0, 0.0};
    e.kind = static_cast<DeviceKind>(kind);
    return e;
}

// The credential file checked as any secret file is when it exists (a file another user
// owns could hold their principals; one others can read gives away the hashes), or made
// 0600 before SQLite opens it, so that it is never readable by others, not even for a moment.
void prepare_credential_file(const std::filesystem::path& file) {
    const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
    if (fd >= 0) {
        ::close(fd);
        return;
    }
    if (errno != EEXIST)
        throw core::IoError(fmt::format("{}: cannot create the credential file ({})", file.string(),
                                        std::strerror(errno)));
    check_secret_file(file, "the credential file");
}

}  // namespace

std::string random_token() {
    std::array<std::uint8_t, 16> bytes{};
    os_random(bytes.data(), bytes.size());
    std::string hex;
    for (std::uint8_t b : bytes) hex += fmt::format("{:02x}", b);
    return hex;
}

SecretHash SecretHash::of(const std::string& secret) {
    SecretHash h;
    os_random(h.salt.data(), h.salt.size());
    h.hash = sha256(h.salt, secret);
    return h;
}

bool SecretHash::matches(const std::string& secret) const {
    const auto candidate = sha256(salt, secret);
    return CRYPTO_memcmp(candidate.data(), hash.data(), hash.size()) == 0;
}

bool DeviceEnrollment::admits(const Hello& h) const {
    constexpr double kSlack = 1.0 + 1e-9;
    return h.kind == kind && h.rating_kw <= rating_kw * kSlack && h.e_cap_j <= e_cap_j * kSlack;
}

void Credentials::add_device(const std::string& vpp,
                             std::uint32_t id,
                             const SecretHash& h,
                             bool revoked,
                             std::optional<DeviceEnrollment> enrolled) {
    devices_[vpp][id] = DeviceEntry{h, revoked, enrolled};
}

void Credentials::add_principal(const std::string& name,
                                Role role,
                                const SecretHash& h,
                                bool revoked) {
    principals_.push_back({name, role, h, revoked});
}

void Credentials::add_principal_token(const std::string& name,
                                      Role role,
                                      const std::string& token) {
    if (!token.empty()) add_principal(name, role, SecretHash::of(token), false);
}

void Credentials::merge(const Credentials& other) {
    for (const auto& [vpp, devices] : other.devices_)
        for (const auto& [id, e] : devices) devices_[vpp][id] = e;
    principals_.insert(principals_.end(), other.principals_.begin(), other.principals_.end());
    open_devices |= other.open_devices;
}

Credentials::DeviceCheck Credentials::check_device(const std::string& vpp,
                                                   std::uint32_t id,
                                                   const std::string& token) const {
    const auto v = devices_.find(vpp);
    if (v != devices_.end()) {
        const auto d = v->second.find(id);
        if (d != v->second.end()) {
            if (d->second.revoked) return DeviceCheck::kRevoked;
            return d->second.hash.matches(token) ? DeviceCheck::kOk : DeviceCheck::kWrongToken;
        }
    }
    return open_devices ? DeviceCheck::kOk : DeviceCheck::kUnknown;
}

bool Credentials::device_revoked(const std::string& vpp, std::uint32_t id) const {
    const auto v = devices_.find(vpp);
    if (v == devices_.end()) return false;
    const auto d = v->second.find(id);
    return d != v->second.end() && d->second.revoked;
}

std::optional<DeviceEnrollment> Credentials::enrollment(const std::string& vpp,
                                                        std::uint32_t id) const {
    const auto v = devices_.find(vpp);
    if (v == devices_.end()) return std::nullopt;
    const auto d = v->second.find(id);
    return d != v->second.end() ? d->second.enrolled : std::nullopt;
}

std::optional<Role> Credentials::role_of(const std::string& token) const {
    if (token.empty()) return std::nullopt;
    // Every principal is tried (there are few), so the time does not tell which matched.
    std::optional<Role> role;
    for (const auto& p : principals_)
        if (p.hash.matches(token) && !p.revoked && !role) role = p.role;
    return role;
}

bool Credentials::has_principal_with(Role role) const {
    for (const auto& p : principals_)
        if (p.role == role && !p.revoked) return true;
    return false;
}

struct CredentialStore::Impl {
    detail::SqliteDb db;
    explicit Impl(const std::filesystem::path& f) : db(f) {}
};

CredentialStore::CredentialStore(const std::filesystem::path& file) {
    prepare_credential_file(file);
    impl_ = std::make_unique<Impl>(file);
    impl_->db.exec(
        "CREATE TABLE IF NOT EXISTS devices (vpp TEXT NOT NULL, id INTEGER NOT NULL, "
        "salt BLOB NOT NULL, hash BLOB NOT NULL, revoked INTEGER NOT NULL DEFAULT 0, "
        "created TEXT NOT NULL, PRIMARY KEY (vpp, id));"
        "CREATE TABLE IF NOT EXISTS principals (name TEXT PRIMARY KEY, role TEXT NOT NULL, "
        "salt BLOB NOT NULL, hash BLOB NOT NULL, revoked INTEGER NOT NULL DEFAULT 0, "
        "created TEXT NOT NULL);");
    // A file from before enrollment recorded devices: the columns added, empty (NULL).
    auto has =
        impl_->db.prepare("SELECT COUNT(*) FROM pragma_table_info('devices') WHERE name = 'kind'");
    if (has.step() && has.integer(0) == 0)
        impl_->db.exec(
            "ALTER TABLE devices ADD COLUMN kind INTEGER;"
            "ALTER TABLE devices ADD COLUMN rating_kw REAL;"
            "ALTER TABLE devices ADD COLUMN e_cap_j REAL;");
}

CredentialStore::~CredentialStore() = default;

std::vector<std::pair<std::uint32_t, std::string>> CredentialStore::add_devices(
    const std::string& vpp,
    std::uint32_t first,
    std::uint32_t last,
    const std::function<std::optional<DeviceEnrollment>(std::uint32_t)>& enrolled) {
    std::vector<std::pair<std::uint32_t, std::string>> tokens;
    detail::SqliteTransaction tx(impl_->db);
    auto put = impl_->db.prepare(
        "INSERT OR REPLACE INTO devices (vpp, id, salt, hash, revoked, created, kind, rating_kw, "
        "e_cap_j) VALUES (?, ?, ?, ?, 0, ?, ?, ?, ?)");
    const std::string now = utc_now();
    for (std::uint64_t id = first; id <= last; ++id) {
        std::string token = random_token();
        const SecretHash h = SecretHash::of(token);
        const auto e = enrolled ? enrolled(static_cast<std::uint32_t>(id)) : std::nullopt;
        put.bind(1, vpp)
            .bind(2, static_cast<std::int64_t>(id))
            .bind(3, std::span<const std::uint8_t>(h.salt))
            .bind(4, std::span<const std::uint8_t>(h.hash))
            .bind(5, now);
        if (e)
            put.bind(6, static_cast<std::int64_t>(e->kind))
                .bind(7, e->rating_kw)
                .bind(8, e->e_cap_j);
        else
            put.bind_null(6).bind_null(7).bind_null(8);
        put.run();
        tokens.emplace_back(static_cast<std::uint32_t>(id), std::move(token));
    }
    tx.commit();
    return tokens;
}

std::int64_t CredentialStore::revoke_devices(const std::string& vpp,
                                             std::uint32_t first,
                                             std::uint32_t last) {
    auto s =
        impl_->db.prepare("UPDATE devices SET revoked = 1 WHERE vpp = ? AND id BETWEEN ? AND ?");
    s.bind(1, vpp).bind(2, std::int64_t{first}).bind(3, std::int64_t{last}).run();
    return sqlite3_changes(impl_->db.handle());
}

std::vector<DeviceCredentialRow> CredentialStore::list_devices(const std::string& vpp) const {
    auto s = impl_->db.prepare(
        "SELECT vpp, id, revoked, created, kind, rating_kw, e_cap_j FROM devices "
        "WHERE ? = '' OR vpp = ? ORDER BY vpp, id");
    s.bind(1, vpp).bind(2, vpp);
    std::vector<DeviceCredentialRow> rows;
    while (s.step())
        rows.push_back({s.text(0), static_cast<std::uint32_t>(s.integer(1)), s.integer(2) != 0,
                        enrollment_at(s, 4), s.text(3)});
    return rows;
}

std::string CredentialStore::add_principal(const std::string& name, Role role) {
    std::string token = random_token();
    const SecretHash h = SecretHash::of(token);
    impl_->db
        .prepare(
            "INSERT OR REPLACE INTO principals (name, role, salt, hash, revoked, created) "
            "VALUES (?, ?, ?, ?, 0, ?)")
        .bind(1, name)
        .bind(2, std::string(to_string(role)))
        .bind(3, std::span<const std::uint8_t>(h.salt))
        .bind(4, std::span<const std::uint8_t>(h.hash))
        .bind(5, utc_now())
        .run();
    return token;
}

bool CredentialStore::revoke_principal(const std::string& name) {
    impl_->db.prepare("UPDATE principals SET revoked = 1 WHERE name = ?").bind(1, name).run();
    return sqlite3_changes(impl_->db.handle()) > 0;
}

std::vector<PrincipalRow> CredentialStore::list_principals() const {
    auto s = impl_->db.prepare("SELECT name, role, revoked, created FROM principals ORDER BY name");
    std::vector<PrincipalRow> rows;
    while (s.step()) {
        PrincipalRow r{s.text(0), Role::kViewer, s.integer(2) != 0, s.text(3)};
        core::parse_enum<Role>(kRoleNames, s.text(1), &r.role);
        rows.push_back(std::move(r));
    }
    return rows;
}

Credentials CredentialStore::load() const {
    Credentials c;
    auto d = impl_->db.prepare(
        "SELECT vpp, id, salt, hash, revoked, kind, rating_kw, e_cap_j FROM devices");
    while (d.step()) {
        SecretHash h{to_array<16>(d.blob(2)), to_array<32>(d.blob(3))};
        c.add_device(d.text(0), static_cast<std::uint32_t>(d.integer(1)), h, d.integer(4) != 0,
                     enrollment_at(d, 5));
    }
    auto p = impl_->db.prepare("SELECT name, role, salt, hash, revoked FROM principals");
    while (p.step()) {
        Role role = Role::kViewer;
        if (!core::parse_enum<Role>(kRoleNames, p.text(1), &role)) continue;
        c.add_principal(p.text(0), role, {to_array<16>(p.blob(2)), to_array<32>(p.blob(3))},
                        p.integer(4) != 0);
    }
    return c;
}

std::int64_t CredentialStore::version() const {
    return impl_->db.data_version();
}

Credentials principals_from_environment() {
    Credentials c;
    for (const auto& [role, name] : kTokenVariables)
        c.add_principal_token(std::string("env:") + name, role, token_from_environment(role));
    return c;
}

std::string token_from_environment(Role role) {
    for (const auto& [r, name] : kTokenVariables)
        if (r == role)
            if (const char* v = std::getenv(name)) return v;
    return {};
}

void write_token_file(const std::filesystem::path& file,
                      const std::vector<std::pair<std::uint32_t, std::string>>& tokens) {
    std::string text;
    for (const auto& [id, token] : tokens) text += fmt::format("{} {}\n", id, token);
    write_secret_file(file, text, "the token file");
}

std::unordered_map<std::uint32_t, std::string> read_token_file(const std::filesystem::path& file) {
    std::istringstream in(read_secret_file(file, "the token file"));
    std::unordered_map<std::uint32_t, std::string> tokens;
    int line_no = 0;
    for (std::string line; std::getline(in, line);) {
        ++line_no;
        if (line.empty()) continue;
        std::istringstream ss(line);
        std::int64_t id = -1;
        std::string token, rest;
        if (!(ss >> id >> token) || (ss >> rest) || id < 0 || id > 0xFFFFFFFFll)
            throw core::IoError(
                fmt::format("{}:{}: expected 'device_id token'", file.string(), line_no));
        tokens[static_cast<std::uint32_t>(id)] = token;
    }
    return tokens;
}

}  // namespace packetgrid::net
