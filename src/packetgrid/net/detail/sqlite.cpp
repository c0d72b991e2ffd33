// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/sqlite.hpp"

#include <fmt/format.h>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::net::detail {

SqliteDb::SqliteDb(const std::filesystem::path& file) : file_(file.string()) {
    const int rc =
        sqlite3_open_v2(file_.c_str(), &db_,
                        SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
    if (rc != SQLITE_OK) {
        const std::string why = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
        sqlite3_close(db_);
        db_ = nullptr;
        throw core::IoError(fmt::format("{}: cannot open: {}", file_, why));
    }
    sqlite3_busy_timeout(db_, 5000);
    exec("PRAGMA journal_mode=WAL");
    exec("PRAGMA synchronous=NORMAL");
}

SqliteDb::~SqliteDb() {
    if (db_) sqlite3_close(db_);
}

void SqliteDb::fail(const std::string& what) const {
    throw core::IoError(fmt::format("{}: {}: {}", file_, what, sqlite3_errmsg(db_)));
}

void SqliteDb::exec(const std::string& sql) {
    char* err = nullptr;
    if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
        const std::string why = err ? err : "error";
        sqlite3_free(err);
        throw core::IoError(fmt::format("{}: {}: {}", file_, sql.substr(0, 40), why));
    }
}

SqliteStatement SqliteDb::prepare(const std::string& sql) {
    return SqliteStatement(*this, sql);
}

std::int64_t SqliteDb::data_version() {
    auto s = prepare("PRAGMA data_version");
    s.step();
    const std::int64_t v = s.integer(0);
    s.run();
    return v;
}

SqliteStatement::SqliteStatement(SqliteDb& db, const std::string& sql) : db_(&db) {
    if (sqlite3_prepare_v2(db.handle(), sql.c_str(), -1, &stmt_, nullptr) != SQLITE_OK)
        db.fail("cannot prepare '" + sql.substr(0, 40) + "'");
}

SqliteStatement::~SqliteStatement() {
    if (stmt_) sqlite3_finalize(stmt_);
}

SqliteStatement& SqliteStatement::bind(int i, std::int64_t v) {
    sqlite3_bind_int64(stmt_, i, v);
    return *this;
}
SqliteStatement& SqliteStatement::bind(int i, double v) {
    sqlite3_bind_double(stmt_, i, v);
    return *this;
}
SqliteStatement& SqliteStatement::bind_null(int i) {
    sqlite3_bind_null(stmt_, i);
    return *this;
}
SqliteStatement& SqliteStatement::bind(int i, const std::string& v) {
    sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
}
SqliteStatement& SqliteStatement::bind(int i, std::span<const std::uint8_t> blob) {
    sqlite3_bind_blob(stmt_, i, blob.data(), static_cast<int>(blob.size()), SQLITE_TRANSIENT);
    return *this;
}

bool SqliteStatement::step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
    if (rc != SQLITE_DONE) db_->fail("step failed");
    return false;
}

void SqliteStatement::run() {
    while (step()) {
    }
}

int SqliteStatement::type(int c) const {
    return sqlite3_column_type(stmt_, c);
}
std::int64_t SqliteStatement::integer(int c) const {
    return sqlite3_column_int64(stmt_, c);
}
double SqliteStatement::real(int c) const {
    return sqlite3_column_double(stmt_, c);
}
bool SqliteStatement::is_null(int c) const {
    return sqlite3_column_type(stmt_, c) == SQLITE_NULL;
}
std::string SqliteStatement::text(int c) const {
    const auto* p = sqlite3_column_text(stmt_, c);
    return p ? std::string(reinterpret_cast<const char*>(p),
                           static_cast<std::size_t>(sqlite3_column_bytes(stmt_, c)))
             : std::string();
}
std::vector<std::uint8_t> SqliteStatement::blob(int c) const {
    const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(stmt_, c));
    return std::vector<std::uint8_t>(p, p + sqlite3_column_bytes(stmt_, c));
}

}  // namespace packetgrid::net::detail
