// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/state_store.hpp"

#include <fmt/format.h>
#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/net/grid_protocol.hpp"

namespace packetgrid::net::detail {

namespace {

std::string counters_json(HubCounters c) {
    nlohmann::json j;
    c.visit([&](const char* name, std::int64_t& v) { j[name] = v; });
    for (int e = 0; e < kErrorCodeCount; ++e) j["errors_by_code"].push_back(c.errors_by_code[e]);
    return j.dump();
}

// A stored value that live input could not have carried: the file is damaged, edited or not
// a state this server wrote, and restoring it would put the value into every sum and check
// downstream (a rating of 1e300 kW, a mark below every sequence number).
[[noreturn]] void refuse(const std::filesystem::path& file,
                         const std::string& where,
                         const std::string& what) {
    throw core::IoError(fmt::format(
        "{}: the state file: {}: {}; not restored (the file is damaged or was not written "
        "by this server)",
        file.string(), where, what));
}

// Reads a stored row's values, each checked against the bounds live input has.
struct RowReader {
    const std::filesystem::path& file;
    const SqliteStatement& row;
    std::string where;

    double real(int column, const char* key, double lo, double hi) const {
        const int t = row.type(column);
        const double v = row.real(column);
        if (t != SQLITE_FLOAT && t != SQLITE_INTEGER)
            refuse(file, where, fmt::format("{} is not a number", key));
        if (!(std::isfinite(v) && v >= lo && v <= hi))
            refuse(file, where, fmt::format("{} = {} is not in [{}, {}]", key, v, lo, hi));
        return v;
    }
    std::int64_t integer(int column, const char* key, std::int64_t lo, std::int64_t hi) const {
        if (row.type(column) != SQLITE_INTEGER)
            refuse(file, where, fmt::format("{} is not an integer", key));
        const std::int64_t v = row.integer(column);
        if (v < lo || v > hi)
            refuse(file, where, fmt::format("{} = {} is not in [{}, {}]", key, v, lo, hi));
        return v;
    }
    bool flag(int column, const char* key) const { return integer(column, key, 0, 1) != 0; }
};

HubCounters counters_from(const std::filesystem::path& file,
                          const std::string& where,
                          const std::string& text) {
    HubCounters c;
    const auto j = nlohmann::json::parse(text, nullptr, false);
    if (!j.is_object()) refuse(file, where, "the counters are not a JSON object");
    auto count = [&](const nlohmann::json& n, const std::string& name) {
        const bool ok = n.is_number_unsigned()
                            ? n.get<std::uint64_t>() <= static_cast<std::uint64_t>(INT64_MAX)
                            : n.is_number_integer() && n.get<std::int64_t>() >= 0;
        if (!ok) refuse(file, where, fmt::format("counter {} = {} is not a count", name, n.dump()));
        return n.get<std::int64_t>();
    };
    // A counter a newer server added is missing from an older file: it starts at 0.
    c.visit([&](const char* name, std::int64_t& v) {
        if (j.contains(name)) v = count(j[name], name);
    });
    if (const auto e = j.find("errors_by_code"); e != j.end()) {
        if (!e->is_array()) refuse(file, where, "errors_by_code is not an array");
        for (int i = 0; i < kErrorCodeCount && i < static_cast<int>(e->size()); ++i)
            c.errors_by_code[i] =
                count((*e)[static_cast<std::size_t>(i)], fmt::format("errors_by_code[{}]", i));
    }
    return c;
}

DurableDevice device_from(const std::filesystem::path& file,
                          const SqliteStatement& d,
                          const TimeBase& base) {
    const std::string vpp = d.text(0);
    const RowReader first{file, d, fmt::format("a device of '{}'", vpp)};
    DurableDevice x;
    x.id = static_cast<std::uint32_t>(
        first.integer(1, "id", 0, static_cast<std::int64_t>(kMaxDeviceId)));
    const RowReader r{file, d, fmt::format("device {} of '{}'", x.id, vpp)};
    x.kind = static_cast<DeviceKind>(r.integer(2, "kind", 0, kDeviceKindCount - 1));
    x.rating_kw = r.real(3, "rating_kw", kMinRatingKw, kMaxRatingKw);
    x.e_cap_j = r.real(4, "e_cap_j", 0.0, kMaxEnergyCapJ);
    x.last_seq = static_cast<std::uint64_t>(
        r.integer(5, "last_seq", 0, static_cast<std::int64_t>(kMaxSequence)));
    x.has_seq = r.flag(6, "has_seq");
    x.packet = r.flag(7, "packet");
    x.packet_mode = r.flag(8, "packet_mode") ? PacketMode::kDischarge : PacketMode::kCharge;
    // Wall-clock seconds (Unix): finite and not before 1970.
    const double start_wall = r.real(9, "packet_start_wall", 0.0, 1e12);
    const double end_wall = r.real(10, "packet_end_wall", 0.0, 1e12);
    if (x.packet && end_wall < start_wall)
        refuse(file, r.where,
               fmt::format("its packet ends ({}) before it starts ({})", end_wall, start_wall));
    x.packet_start_s = base.to_server(start_wall);
    x.packet_end_s = base.to_server(end_wall);
    return x;
}

double wall_now_s() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}

// The tables, made before the statements that write them are prepared; then one write, so
// that a file this server cannot write (read-only, a full disk) fails its start.
SqliteDb& with_tables(SqliteDb& db, const std::filesystem::path& file) {
    ::chmod(file.c_str(), 0600);
    db.exec(
        "CREATE TABLE IF NOT EXISTS devices (vpp TEXT NOT NULL, id INTEGER NOT NULL, "
        "kind INTEGER NOT NULL, rating_kw REAL NOT NULL, e_cap_j REAL NOT NULL, "
        "last_seq INTEGER NOT NULL, has_seq INTEGER NOT NULL, packet INTEGER NOT NULL, "
        "packet_mode INTEGER NOT NULL, packet_start_wall REAL NOT NULL, "
        "packet_end_wall REAL NOT NULL, PRIMARY KEY (vpp, id));"
        "CREATE TABLE IF NOT EXISTS hubs (vpp TEXT PRIMARY KEY, p_ref_mw REAL NOT NULL, "
        "counters TEXT NOT NULL, saved_at_wall REAL NOT NULL);"
        "CREATE TABLE IF NOT EXISTS opened (at_wall REAL NOT NULL);");
    SqliteTransaction tx(db);
    db.exec("DELETE FROM opened");
    db.prepare("INSERT INTO opened (at_wall) VALUES (?)").bind(1, wall_now_s()).run();
    tx.commit();
    return db;
}

}  // namespace

StateStore::StateStore(const std::filesystem::path& file)
    : file_(file),
      lock_(file),
      db_(file),
      put_device_(with_tables(db_, file),
                  "INSERT OR REPLACE INTO devices (vpp, id, kind, rating_kw, e_cap_j, last_seq, "
                  "has_seq, packet, packet_mode, packet_start_wall, packet_end_wall) "
                  "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"),
      put_hub_(db_,
               "INSERT OR REPLACE INTO hubs (vpp, p_ref_mw, counters, saved_at_wall) "
               "VALUES (?, ?, ?, ?)") {}

StateStore::Saved StateStore::load(const TimeBase& base) {
    Saved saved;
    auto h = db_.prepare("SELECT vpp, p_ref_mw, counters, saved_at_wall FROM hubs");
    while (h.step()) {
        const RowReader r{file_, h, fmt::format("VPP '{}'", h.text(0))};
        DurableHub& hub = saved.hubs[h.text(0)];
        hub.p_ref_mw = r.real(1, "p_ref_mw", -kMaxReferenceMw, kMaxReferenceMw);
        hub.counters = counters_from(file_, r.where, h.text(2));
        saved.saved_at_wall_s =
            std::max(saved.saved_at_wall_s, r.real(3, "saved_at_wall", 0.0, 1e12));
    }
    auto d = db_.prepare(
        "SELECT vpp, id, kind, rating_kw, e_cap_j, last_seq, has_seq, packet, packet_mode, "
        "packet_start_wall, packet_end_wall FROM devices ORDER BY vpp, id");
    while (d.step()) saved.hubs[d.text(0)].devices.push_back(device_from(file_, d, base));
    return saved;
}

void StateStore::write(const std::vector<std::pair<std::string, DurableHub>>& changes,
                       const TimeBase& base,
                       double now_wall_s) {
    SqliteTransaction tx(db_);
    auto& put = put_device_;
    auto& hub = put_hub_;
    for (const auto& [vpp, c] : changes) {
        for (const DurableDevice& x : c.devices)
            put.bind(1, vpp)
                .bind(2, static_cast<std::int64_t>(x.id))
                .bind(3, static_cast<std::int64_t>(x.kind))
                .bind(4, x.rating_kw)
                .bind(5, x.e_cap_j)
                .bind(6, static_cast<std::int64_t>(x.last_seq))
                .bind(7, std::int64_t{x.has_seq})
                .bind(8, std::int64_t{x.packet})
                .bind(9, std::int64_t{x.packet_mode == PacketMode::kDischarge})
                .bind(10, base.to_wall(x.packet_start_s))
                .bind(11, base.to_wall(x.packet_end_s))
                .run();
        hub.bind(1, vpp)
            .bind(2, c.p_ref_mw)
            .bind(3, counters_json(c.counters))
            .bind(4, now_wall_s)
            .run();
    }
    tx.commit();
}

}  // namespace packetgrid::net::detail
