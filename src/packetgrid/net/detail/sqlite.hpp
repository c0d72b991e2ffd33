// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: a thin RAII layer over SQLite (Debian libsqlite3-dev) for the
// credential file and the server's durable state. Every failure throws core::IoError naming
// the file and SQLite's message.

#include <sqlite3.h>

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace packetgrid::net::detail {

class SqliteStatement;

class SqliteDb {
  public:
    /// Opens (creating) `file` in WAL mode with synchronous=NORMAL: a commit survives the
    /// process being killed (it is in the WAL), and is fsynced at checkpoints.
    explicit SqliteDb(const std::filesystem::path& file);
    ~SqliteDb();
    SqliteDb(const SqliteDb&) = delete;
    SqliteDb& operator=(const SqliteDb&) = delete;

    void exec(const std::string& sql);
    SqliteStatement prepare(const std::string& sql);
    /// PRAGMA data_version: changes when another connection has committed since.
    std::int64_t data_version();
    const std::string& file() const { return file_; }
    sqlite3* handle() { return db_; }
    [[noreturn]] void fail(const std::string& what) const;

  private:
    sqlite3* db_ = nullptr;
    std::string file_;
};

class SqliteStatement {
  public:
    SqliteStatement(SqliteDb& db, const std::string& sql);
    ~SqliteStatement();
    SqliteStatement(SqliteStatement&& o) noexcept : db_(o.db_), stmt_(o.stmt_) {
        o.stmt_ = nullptr;
    }
    SqliteStatement(const SqliteStatement&) = delete;

    SqliteStatement& bind(int i, std::int64_t v);
    SqliteStatement& bind(int i, double v);
    SqliteStatement& bind(int i, const std::string& v);
    SqliteStatement& bind(int i, std::span<const std::uint8_t> blob);
    SqliteStatement& bind_null(int i);
    /// One step: true while a row is there; resets the statement when done.
    bool step();
    /// Runs to the end and resets (for statements without rows).
    void run();
    /// SQLITE_INTEGER, SQLITE_FLOAT, SQLITE_TEXT, SQLITE_BLOB or SQLITE_NULL: what the row
    /// holds, whatever the column was declared as (SQLite keeps what it is given).
    int type(int column) const;
    std::int64_t integer(int column) const;
    double real(int column) const;
    bool is_null(int column) const;
    std::string text(int column) const;
    std::vector<std::uint8_t> blob(int column) const;

  private:
    SqliteDb* db_;
    sqlite3_stmt* stmt_ = nullptr;
};

/// BEGIN IMMEDIATE ... COMMIT; rolled back if not committed.
class SqliteTransaction {
  public:
    explicit SqliteTransaction(SqliteDb& db) : db_(db) { db_.exec("BEGIN IMMEDIATE"); }
    ~SqliteTransaction() {
        if (!done_) sqlite3_exec(db_.handle(), "ROLLBACK", nullptr, nullptr, nullptr);
    }
    void commit() {
        db_.exec("COMMIT");
        done_ = true;
    }

  private:
    SqliteDb& db_;
    bool done_ = false;
};

}  // namespace packetgrid::net::detail
