// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/state_store.hpp"

#include <fmt/format.h>
#include <sys/stat.h>

#include <nlohmann/json.hpp>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::net::detail {

namespace {

std::string counters_json(HubCounters c) {
    nlohmann::json j;
    c.visit([&](const char* name, std::int64_t& v) { j[name] = v; });
    for (int e = 0; e < kErrorCodeCount; ++e) j["errors_by_code"].push_back(c.errors_by_code[e]);
    return j.dump();
}

HubCounters counters_from(const std::string& text) {
    HubCounters c;
    const auto j = nlohmann::json::parse(text, nullptr, false);
    if (!j.is_object()) return c;
    c.visit([&](const char* name, std::int64_t& v) {
        if (j.contains(name) && j[name].is_number_integer()) v = j[name].get<std::int64_t>();
    });
    if (j.contains("errors_by_code") && j["errors_by_code"].is_array())
        for (int e = 0; e < kErrorCodeCount && e < static_cast<int>(j["errors_by_code"].size());
             ++e)
            if (const auto& n = j["errors_by_code"][static_cast<std::size_t>(e)];
                n.is_number_integer())
                c.errors_by_code[e] = n.get<std::int64_t>();
    return c;
}

// The tables, made before the statements that write them are prepared.
SqliteDb& with_tables(SqliteDb& db, const std::filesystem::path& file) {
    ::chmod(file.c_str(), 0600);
    db.exec(
        "CREATE TABLE IF NOT EXISTS devices (vpp TEXT NOT NULL, id INTEGER NOT NULL, "
        "kind INTEGER NOT NULL, rating_kw REAL NOT NULL, e_cap_j REAL NOT NULL, "
        "last_seq INTEGER NOT NULL, has_seq INTEGER NOT NULL, packet INTEGER NOT NULL, "
        "packet_mode INTEGER NOT NULL, packet_start_wall REAL NOT NULL, "
        "packet_end_wall REAL NOT NULL, PRIMARY KEY (vpp, id));"
        "CREATE TABLE IF NOT EXISTS hubs (vpp TEXT PRIMARY KEY, p_ref_mw REAL NOT NULL, "
        "counters TEXT NOT NULL, saved_at_wall REAL NOT NULL);");
    return db;
}

}  // namespace

StateStore::StateStore(const std::filesystem::path& file)
    : db_(file),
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
        DurableHub& hub = saved.hubs[h.text(0)];
        hub.p_ref_mw = h.real(1);
        hub.counters = counters_from(h.text(2));
        saved.saved_at_wall_s = std::max(saved.saved_at_wall_s, h.real(3));
    }
    auto d = db_.prepare(
        "SELECT vpp, id, kind, rating_kw, e_cap_j, last_seq, has_seq, packet, packet_mode, "
        "packet_start_wall, packet_end_wall FROM devices ORDER BY vpp, id");
    while (d.step()) {
        DurableDevice x;
        x.id = static_cast<std::uint32_t>(d.integer(1));
        const std::int64_t kind = d.integer(2);
        if (kind < 0 || kind >= kDeviceKindCount)
            throw core::IoError(
                fmt::format("state store: device {} of '{}' has kind {}, not one "
                            "of 0-{}",
                            x.id, d.text(0), kind, kDeviceKindCount - 1));
        x.kind = static_cast<DeviceKind>(kind);
        x.rating_kw = d.real(3);
        x.e_cap_j = d.real(4);
        x.last_seq = static_cast<std::uint64_t>(d.integer(5));
        x.has_seq = d.integer(6) != 0;
        x.packet = d.integer(7) != 0;
        x.packet_mode = d.integer(8) == 1 ? PacketMode::kDischarge : PacketMode::kCharge;
        x.packet_start_s = base.to_server(d.real(9));
        x.packet_end_s = base.to_server(d.real(10));
        saved.hubs[d.text(0)].devices.push_back(x);
    }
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
