// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/durable_ledger.hpp"

#include <fmt/format.h>

#include <chrono>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::net::detail {

namespace {
double wall_now_s() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
        .count();
}
}  // namespace

DurableLedger::DurableLedger(asio::io_context& ioc,
                             const std::filesystem::path& file,
                             std::vector<DurableVpp> vpps,
                             std::function<void(const std::string&)> fail)
    : ioc_(ioc), vpps_(std::move(vpps)), fail_(std::move(fail)) {
    if (!file.empty()) store_ = std::make_unique<StateStore>(file);
}

void DurableLedger::restore(const TimeBase& base) {
    base_ = base;
    if (!store_) return;
    const StateStore::Saved saved = store_->load(base);
    for (auto& v : vpps_) {
        const auto it = saved.hubs.find(v.name);
        if (it == saved.hubs.end()) continue;
        v.hub->restore(it->second, 0.0);
        restored_ = true;
    }
    if (restored_) downtime_s_ = base.t0_wall_s - saved.saved_at_wall_s;
}

std::string DurableLedger::not_writable() const {
    if (!store_) return {};
    if (!failed_.empty()) return "a write of the state failed";
    return store_->cannot_write();
}

void DurableLedger::deliver(const std::shared_ptr<Session>& s,
                            std::string frame,
                            bool durable,
                            bool then_close) {
    if (!(durable && store_)) {
        if (frame.empty())
            s->close();
        else
            s->send_now(std::move(frame), then_close);
        return;
    }
    held_.push_back({s, std::move(frame), then_close});
    if (!flush_posted_) {
        // After every frame already read: one transaction for all of them.
        flush_posted_ = true;
        asio::post(ioc_, [this] { flush(); });
    }
}

void DurableLedger::flush(bool full) {
    flush_posted_ = false;
    if (!failed_.empty()) return;  // stopping: what is held waits for a write that never came
    const double now_wall_s = wall_now_s();
    full = full || now_wall_s - full_write_wall_s_ >= 1.0;
    bool ledger = false;
    for (const auto& v : vpps_) ledger = ledger || v.hub->has_ledger_changes();
    if (store_ && (full || ledger)) {
        std::vector<std::pair<std::string, DurableHub>> changes;
        for (auto& v : vpps_) changes.emplace_back(v.name, v.hub->take_changes(full));
        try {
            // A file deleted or replaced under the server takes every later write with it: the
            // next start would restore an older state, or none (grants and marks lost).
            if (std::string why = store_->moved_away(); !why.empty())
                throw core::IoError(
                    fmt::format("{}: the state file {}", store_->file().string(), why));
            store_->write(changes, base_, now_wall_s);
            ++commits_;
            if (full) full_write_wall_s_ = now_wall_s;
        } catch (const core::Error& e) {
            // A server that cannot keep its ledger stops before granting more.
            failed_ = std::string("the state cannot be written: ") + e.what();
            return fail_(failed_);
        }
    }
    std::vector<Held> held;
    held.swap(held_);
    for (auto& h : held)
        if (auto s = h.session.lock()) {
            if (h.frame.empty())
                s->close();
            else
                s->send_now(std::move(h.frame), h.then_close);
        }
}

}  // namespace packetgrid::net::detail
