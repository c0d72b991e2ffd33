// SPDX-License-Identifier: MIT
#include "packetgrid/net/emulator.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <thread>
#include <unordered_map>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/core/options.hpp"
#include "packetgrid/core/speed.hpp"
#include "packetgrid/net/broker_subjects.hpp"
#include "packetgrid/net/device_transport.hpp"
#include "packetgrid/net/protocol.hpp"
#include "packetgrid/net/shard_protocol.hpp"

namespace packetgrid::net {

bool EmulatorOptions::is_valid(core::Refusal* why) const {
    PG_CHECK_OPTION(why, connections, connections >= 0);
    PG_CHECK_OPTION(why, shards, shards >= 1 && shards <= 1024);
    PG_CHECK_OPTION(why, steps, steps >= 0);
    PG_CHECK_OPTION(why, speed, speed == 0.0 || core::is_valid_speed(speed));
    PG_CHECK_OPTION(why, timeout_s, timeout_s > 0.0 && timeout_s <= 600.0);
    PG_CHECK_OPTION(why, backoff_initial_s, backoff_initial_s > 0.0);
    PG_CHECK_OPTION(why, backoff_max_s, backoff_max_s >= backoff_initial_s);
    return true;
}

namespace {

using clock = std::chrono::steady_clock;

// Messages per frame at most: well inside the server's default size and batch limits.
constexpr std::size_t kItemsPerFrame = 2000;

DeviceKind device_kind(pem::DeviceClass c) {
    switch (c) {
        case pem::DeviceClass::kBattery:
            return DeviceKind::kBattery;
        case pem::DeviceClass::kHeatPump:
            return DeviceKind::kHeatPump;
        case pem::DeviceClass::kEvCharger:
            return DeviceKind::kEvCharger;
        case pem::DeviceClass::kWaterHeater:
            break;
    }
    return DeviceKind::kWaterHeater;
}

DeviceMode device_mode(pem::Mode m) {
    switch (m) {
        case pem::Mode::kOff:
            return DeviceMode::kIdle;
        case pem::Mode::kCharge:
            return DeviceMode::kCharging;
        case pem::Mode::kDischarge:
            return DeviceMode::kDischarging;
        case pem::Mode::kOptOutOn:
        case pem::Mode::kOptOutOff:
            return DeviceMode::kOptedOut;
    }
    return DeviceMode::kIdle;
}

// One connection and the devices it carries (in id order), to one shard (or server).
struct Link {
    std::unique_ptr<DeviceTransport> transport;  // null while down
    std::size_t server = 0;                      // its shard
    std::vector<std::uint32_t> devices;
    bool up = false;
    double backoff_s = 0.0;
    clock::time_point next_try;
    // This step's frames: sent, and the replies still to come.
    std::vector<std::string> frames;
    std::vector<clock::time_point> sent_at;
    std::vector<bool> carries_requests;
};

class Emulator {
  public:
    Emulator(const pem::FleetVppOptions& vpp,
             std::uint64_t seed,
             core::ThreadPool* pool,
             const EmulatorOptions& o)
        : vpp_(vpp),
          fleet_(vpp.fleet, seed, pool),
          burn_in_coordinator_(
              vpp.coordinator, seed, fleet_.packet_steps(), fleet_.device_step_s()),
          o_(o) {
        if (o_.shard_servers.empty()) o_.shard_servers = {o_.server};
        per_device_ = o.connections == 0;
        // Each shard's devices (all of them for a whole server), in K links.
        const int n_servers = o_.transport == EmulatorOptions::Transport::kMqtt
                                  ? o_.shards
                                  : static_cast<int>(o_.shard_servers.size());
        std::vector<std::vector<std::uint32_t>> enrolled(static_cast<std::size_t>(n_servers));
        for (std::uint32_t d = 0; d < fleet_.size(); ++d)
            enrolled[static_cast<std::size_t>(n_servers == 1 ? 0 : shard_of_device(d, n_servers))]
                .push_back(d);
        link_of_.assign(fleet_.size(), 0);
        o_.mqtt.timeout_s = o_.timeout_s;
        for (std::size_t j = 0; j < enrolled.size(); ++j) {
            const std::size_t n = enrolled[j].size();
            if (n == 0) continue;  // a shard none of these devices is enrolled in
            const std::size_t k =
                std::max<std::size_t>(1, per_device_ ? n : std::min<std::size_t>(n, o.connections));
            for (std::size_t i = 0; i < k; ++i) {
                Link& l = links_.emplace_back();
                l.server = j;
                l.backoff_s = o.backoff_initial_s;
                l.devices.assign(
                    enrolled[j].begin() + static_cast<std::ptrdiff_t>(n * i / k),
                    enrolled[j].begin() + static_cast<std::ptrdiff_t>(n * (i + 1) / k));
                for (const std::uint32_t d : l.devices) link_of_[d] = links_.size() - 1;
            }
        }
        seq_ = o.first_seq > 0 ? o.first_seq
                               : static_cast<std::uint64_t>(
                                     std::chrono::duration_cast<std::chrono::microseconds>(
                                         std::chrono::system_clock::now().time_since_epoch())
                                         .count());
    }

    EmulatorReport run(const std::function<void(const EmulatorReport&)>& on_step) {
        fleet_.record_devices(true);
        // Lockstep: the server sums two consecutive steps into the first report (its
        // baseline is the one before), so the devices report the burn-in's last two.
        std::vector<Status> first_statuses;
        if (o_.lockstep) {
            pem::burn_in_fleet(fleet_, burn_in_coordinator_, vpp_,
                               vpp_.fleet.lockstep_first_step());
            for (std::uint32_t d = 0; d < fleet_.size(); ++d)
                first_statuses.push_back(status_of(d, 0));
        }
        pem::burn_in_fleet(fleet_, burn_in_coordinator_, vpp_, fleet_.burn_in_steps());
        const auto start = clock::now();
        for (auto& s : links_) connect(s, /*first=*/true);
        if (o_.lockstep) {
            run_lockstep(first_statuses, on_step);
        } else {
            for (std::int64_t k = 0; k < o_.steps && !stopped(); ++k) {
                step();
                ++report_.steps;
                if (on_step) on_step(report_);
                if (o_.speed > 0.0)
                    std::this_thread::sleep_until(
                        start +
                        std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(
                            static_cast<double>(k + 1) * fleet_.device_step_s() / o_.speed)));
            }
        }
        for (auto& s : links_) close_transport(s);
        report_.wall_s = std::chrono::duration<double>(clock::now() - start).count();
        return report_;
    }

  private:
    bool stopped() const { return o_.stop != nullptr && o_.stop->load(); }
    // Closed politely, and gone (through the broker the client then disconnects).
    static void close_transport(Link& s) {
        if (!s.transport) return;
        s.transport->close();
        s.transport.reset();
    }
    // The link's topic is named after its first device: one of its own for a device alone,
    // unique among links since the links partition the devices. The broker knows the link by
    // that device's credential (its id and token), which allows that device's topics only.
    std::unique_ptr<DeviceTransport> connect_mqtt(const Link& s) const {
        const std::uint32_t first = s.devices.front();
        MqttOptions o = o_.mqtt;
        if (const auto token = o_.tokens.find(first); token != o_.tokens.end()) {
            o.username = std::to_string(first);
            o.password = token->second;
        }
        return connect_device_mqtt(
            o, o_.vpp, static_cast<int>(s.server),
            per_device_ ? device_link_client(first) : carried_link_client(first));
    }
    void connect(Link& s, bool first) {
        try {
            close_transport(s);
            if (o_.transport == EmulatorOptions::Transport::kMqtt)
                s.transport = connect_mqtt(s);
            else
                s.transport = connect_device_websocket(o_.shard_servers[s.server], o_.timeout_s);
            std::vector<DeviceMessage> hellos;
            for (const std::uint32_t d : s.devices) {
                const pem::DeviceReading r = fleet_.device(d);
                const auto token = o_.tokens.find(d);
                hellos.push_back(Hello{d, device_kind(r.device_class), r.rating_kw,
                                       fleet_.e_capacity_j(d), o_.vpp,
                                       token != o_.tokens.end() ? token->second : std::string()});
            }
            for (std::size_t i = 0; i < hellos.size(); i += kItemsPerFrame) {
                std::vector<DeviceMessage> chunk(
                    hellos.begin() + static_cast<std::ptrdiff_t>(i),
                    hellos.begin() +
                        static_cast<std::ptrdiff_t>(std::min(hellos.size(), i + kItemsPerFrame)));
                s.transport->send(encode_device_frame(chunk, !per_device_), o_.timeout_s);
                const auto reply = s.transport->receive(o_.timeout_s);
                if (!reply) throw core::IoError("no reply to hello");
                count_errors(*reply);
            }
            s.up = true;
            s.backoff_s = o_.backoff_initial_s;
            if (!first) ++report_.reconnects;
        } catch (const core::IoError& e) {
            if (first && &s == &links_.front())
                throw core::IoError(
                    fmt::format("emulator: cannot reach the VPP server: {}", e.what()));
            s.up = false;
            s.next_try = clock::now() + std::chrono::duration_cast<clock::duration>(
                                            std::chrono::duration<double>(s.backoff_s));
            s.backoff_s = std::min(o_.backoff_max_s, 2.0 * s.backoff_s);
        }
    }

    void count_errors(const std::string& frame) {
        std::vector<ServerMessage> m;
        std::string why;
        if (!parse_server_frame(frame, m, &why)) {
            ++report_.errors;
            return;
        }
        for (const auto& x : m) report_.errors += std::holds_alternative<ProtocolError>(x);
    }

    // The device's own terms of the step just run (pem::Fleet::device_records).
    Status status_of(std::uint32_t d, std::int64_t step) {
        Status s;
        s.device = d;
        s.seq = seq_++;
        s.step = step;
        s.mode = device_mode(fleet_.mode(d));
        s.z = fleet_.z(d);
        s.e_cap_j = fleet_.e_capacity_j(d);
        set_step_terms(fleet_.device_records()[d], &s);
        return s;
    }

    // Lockstep: report, wait for the server's decisions and its go, run the step; repeat.
    void run_lockstep(const std::vector<Status>& first,
                      const std::function<void(const EmulatorReport&)>& on_step) {
        for (auto& s : links_) {
            if (!s.up) throw core::IoError("emulator: a connection could not open (lockstep)");
            std::vector<DeviceMessage> items;
            for (const std::uint32_t d : s.devices) items.push_back(first[d]);
            send_items(s, items);
        }
        std::int64_t step = 1;
        report_lockstep(step);
        for (std::int64_t k = 0; k < o_.steps; ++k) {
            const std::int64_t grants_before = report_.grants;
            for (auto& s : links_)
                if (s.up) await_go(s, step + 1);
            report_.denies += static_cast<std::int64_t>(fleet_.requests().size()) -
                              (report_.grants - grants_before);
            fleet_.apply_grants(granted_);
            fleet_.advance();
            ++step;
            ++report_.steps;
            report_lockstep(step);
            if (on_step) on_step(report_);
        }
        // Every shard's last reports must be read before any shard closes (a closed
        // connection's devices leave the step): a heartbeat each, and its answer.
        for (auto& s : links_) {
            if (!s.up) continue;
            try {
                s.transport->send(encode_device_frame({Heartbeat{}}, false), o_.timeout_s);
            } catch (const core::IoError&) {
                s.up = false;
            }
        }
        for (auto& s : links_) {
            while (s.up) {
                std::optional<std::string> reply;
                try {
                    reply = s.transport->receive(o_.timeout_s);
                } catch (const core::IoError&) {
                    break;  // the shard went with its devices' last step
                }
                if (!reply) throw core::IoError("emulator: no answer to the last heartbeat");
                std::vector<ServerMessage> m;
                std::string why;
                if (parse_server_frame(*reply, m, &why) &&
                    std::any_of(m.begin(), m.end(), [](const ServerMessage& x) {
                        return std::holds_alternative<HeartbeatAck>(x);
                    }))
                    break;
            }
        }
    }

    // Lockstep: a link whose shard went away (it died, or closed the connection) has its
    // devices' requests denied and waits for no go; it is opened again at the start of a
    // step, hellos first, and its devices report from that step on (a shard started again
    // takes up the step of the first report it gets, docs/scale-out.md).
    void link_lost(Link& s) {
        s.up = false;
        s.next_try = clock::now();
        close_transport(s);
    }
    void reopen_links() {
        for (auto& s : links_)
            if (!s.up && clock::now() >= s.next_try) connect(s, false);
    }

    // The requests each link's devices emitted, by link.
    std::vector<std::vector<std::size_t>> requests_by_link() {
        std::vector<std::vector<std::size_t>> out(links_.size());
        const auto requests = fleet_.requests();
        for (std::size_t q = 0; q < requests.size(); ++q)
            out[link_of_[requests[q].device]].push_back(q);
        return out;
    }

    // The requests the devices emitted in `step` and their statuses of it, link by link:
    // requests first, so that a server which has a device's status of a step has its
    // requests of it too (a shard's report of the step carries them, docs/scale-out.md).
    // Built and sent a frame at a time, one link after another: every shard has work from
    // the start, and a shard slow to read holds back only its own links.
    void report_lockstep(std::int64_t step) {
        reopen_links();
        const auto requests = fleet_.requests();
        granted_.assign(requests.size(), 0);
        request_index_.clear();
        const auto by_link = requests_by_link();
        std::vector<std::size_t> sent(links_.size(), 0);  // items of each link sent
        std::vector<DeviceMessage> frame;
        for (bool more = true; more;) {
            more = false;
            for (std::size_t i = 0; i < links_.size(); ++i) {
                Link& s = links_[i];
                const std::size_t n_requests = by_link[i].size();
                const std::size_t total = n_requests + s.devices.size();
                if (sent[i] == total) continue;
                if (!s.up) {
                    report_.requests_while_down += static_cast<std::int64_t>(n_requests);
                    sent[i] = total;
                    continue;
                }
                if (sent[i] == 0) s.sent_at.assign(1, clock::now());
                const std::size_t end = std::min(total, sent[i] + kItemsPerFrame);
                frame.clear();
                for (std::size_t k = sent[i]; k < end; ++k) {
                    if (k < n_requests)
                        frame.emplace_back(std::in_place_type<Request>,
                                           request_of(requests[by_link[i][k]], by_link[i][k]));
                    else
                        frame.emplace_back(std::in_place_type<Status>,
                                           status_of(s.devices[k - n_requests], step));
                }
                sent[i] = end;
                more |= end < total;
                try {
                    s.transport->send(encode_device_frame(frame, !per_device_), o_.timeout_s);
                } catch (const core::IoError&) {
                    report_.requests_while_down += static_cast<std::int64_t>(n_requests);
                    sent[i] = total;
                    link_lost(s);
                }
            }
        }
    }

    Request request_of(const pem::PacketRequest& r, std::size_t index) {
        const std::uint64_t seq = seq_++;
        request_index_[{r.device, seq}] = index;
        ++report_.requests;
        return Request{r.device, seq, r.power_kw > 0 ? PacketMode::kCharge : PacketMode::kDischarge,
                       fleet_.z(r.device)};
    }

    void send_items(Link& s, const std::vector<DeviceMessage>& items) {
        for (std::size_t i = 0; i < items.size(); i += kItemsPerFrame) {
            const std::span<const DeviceMessage> chunk(items.data() + i,
                                                       std::min(items.size() - i, kItemsPerFrame));
            s.transport->send(encode_device_frame(chunk, !per_device_), o_.timeout_s);
        }
    }

    // Reads the shard's replies up to the go for `step`: grants and denies of its requests.
    void await_go(Link& s, std::int64_t step) {
        for (;;) {
            std::optional<std::string> reply;
            try {
                reply = s.transport->receive(o_.timeout_s);
            } catch (const core::IoError&) {
                return link_lost(s);
            }
            if (!reply)
                throw core::IoError(fmt::format(
                    "emulator: no word from the server for {} s in lockstep", o_.timeout_s));
            std::vector<ServerMessage> m;
            std::string why;
            if (!parse_server_frame(*reply, m, &why)) {
                ++report_.errors;
                continue;
            }
            bool go = false;
            for (const auto& x : m) {
                if (const auto* g = std::get_if<Grant>(&x)) {
                    const auto it = request_index_.find({g->device, g->seq});
                    if (it == request_index_.end()) continue;
                    granted_[it->second] = 1;
                    ++report_.grants;
                    report_.request_to_reply_ms.push_back(
                        std::chrono::duration<double, std::milli>(clock::now() - s.sent_at[0])
                            .count());
                } else if (const auto* d = std::get_if<Deny>(&x)) {
                    if (request_index_.count({d->device, d->seq}))
                        report_.request_to_reply_ms.push_back(
                            std::chrono::duration<double, std::milli>(clock::now() - s.sent_at[0])
                                .count());
                } else if (const auto* e = std::get_if<ProtocolError>(&x)) {
                    // A refused report leaves its step incomplete for ever: say so now.
                    throw core::IoError(
                        fmt::format("emulator: the server refused a lockstep report ({}: {})",
                                    to_string(e->code), e->message));
                } else if (const auto* g2 = std::get_if<StepGo>(&x)) {
                    go |= g2->step == step;
                }
            }
            if (go) return;
        }
    }

    void step() {
        fleet_.advance();
        const auto requests = fleet_.requests();
        granted_.assign(requests.size(), 0);
        request_index_.clear();
        // Frames per link: statuses, then requests, a heartbeat closing each batch frame so
        // that every frame is answered.
        const auto by_link = requests_by_link();
        for (std::size_t li = 0; li < links_.size(); ++li) {
            Link& s = links_[li];
            s.frames.clear();
            s.sent_at.clear();
            s.carries_requests.clear();
            if (!s.up && clock::now() >= s.next_try) connect(s, false);
            std::vector<DeviceMessage> items;
            std::vector<DeviceMessage> reqs;
            for (const std::uint32_t d : s.devices) items.push_back(status_of(d, -1));
            for (const std::size_t q : by_link[li]) reqs.push_back(request_of(requests[q], q));
            if (!s.up) {
                report_.requests_while_down += static_cast<std::int64_t>(reqs.size());
                continue;
            }
            if (per_device_) {
                // The paper's layout: single messages; a status gets no reply.
                s.frames.push_back(encode_device_frame({items.front()}, false));
                s.carries_requests.push_back(false);
                for (const auto& r : reqs) {
                    s.frames.push_back(encode_device_frame({r}, false));
                    s.carries_requests.push_back(true);
                }
            } else {
                items.insert(items.end(), reqs.begin(), reqs.end());
                for (std::size_t i = 0; i < items.size(); i += kItemsPerFrame - 1) {
                    std::vector<DeviceMessage> chunk(
                        items.begin() + static_cast<std::ptrdiff_t>(i),
                        items.begin() + static_cast<std::ptrdiff_t>(
                                            std::min(items.size(), i + kItemsPerFrame - 1)));
                    const bool with_requests = std::any_of(
                        chunk.begin(), chunk.end(),
                        [](const DeviceMessage& m) { return std::holds_alternative<Request>(m); });
                    chunk.push_back(Heartbeat{});
                    s.frames.push_back(encode_device_frame(chunk, true));
                    s.carries_requests.push_back(with_requests);
                }
            }
            try {
                for (const auto& f : s.frames) {
                    s.transport->send(f, o_.timeout_s);
                    s.sent_at.push_back(clock::now());
                }
            } catch (const core::IoError&) {
                drop(s, reqs.size());
            }
        }
        const std::int64_t grants_before = report_.grants;
        for (auto& s : links_) collect(s);
        // Denied: every request not granted (a deny, an error, no reply, a connection down).
        report_.denies +=
            static_cast<std::int64_t>(requests.size()) - (report_.grants - grants_before);
        fleet_.apply_grants(granted_);
    }

    void drop(Link& s, std::size_t requests) {
        report_.requests_while_down += static_cast<std::int64_t>(requests);
        s.up = false;
        s.next_try = clock::now();
        s.frames.clear();
    }

    void collect(Link& s) {
        if (!s.up) return;
        for (std::size_t i = 0; i < s.frames.size(); ++i) {
            // A single status frame gets no reply.
            if (per_device_ && !s.carries_requests[i]) continue;
            std::optional<std::string> reply;
            try {
                reply = s.transport->receive(o_.timeout_s);
            } catch (const core::IoError&) {
            }
            if (!reply) {
                drop(s, 0);
                return;
            }
            if (s.carries_requests[i])
                report_.request_to_reply_ms.push_back(
                    std::chrono::duration<double, std::milli>(clock::now() - s.sent_at[i]).count());
            std::vector<ServerMessage> m;
            std::string why;
            if (!parse_server_frame(*reply, m, &why)) {
                ++report_.errors;
                continue;
            }
            for (const auto& x : m) {
                if (const auto* g = std::get_if<Grant>(&x)) {
                    const auto it = request_index_.find({g->device, g->seq});
                    if (it == request_index_.end()) continue;
                    granted_[it->second] = 1;
                    ++report_.grants;
                } else if (std::holds_alternative<ProtocolError>(x)) {
                    ++report_.errors;
                }
            }
        }
    }

    struct Key {
        std::uint32_t device;
        std::uint64_t seq;
        bool operator==(const Key&) const = default;
    };
    struct KeyHash {
        std::size_t operator()(const Key& k) const {
            return std::hash<std::uint64_t>()(k.seq * 31 + k.device);
        }
    };

    const pem::FleetVppOptions& vpp_;
    pem::Fleet fleet_;
    // Stands in for the VPP's coordinator over the burn-in, as the in-process VPP's own does.
    pem::Coordinator burn_in_coordinator_;
    EmulatorOptions o_;
    bool per_device_ = false;
    std::vector<Link> links_;
    std::vector<std::size_t> link_of_;  // device -> its link
    std::uint64_t seq_ = 1;
    std::vector<std::uint8_t> granted_;
    std::unordered_map<Key, std::size_t, KeyHash> request_index_;
    EmulatorReport report_;
};

}  // namespace

std::vector<DeviceEnrollment> fleet_enrollments(const pem::FleetVppOptions& vpp,
                                                std::uint64_t seed,
                                                core::ThreadPool* pool) {
    const pem::Fleet fleet(vpp.fleet, seed, pool);
    std::vector<DeviceEnrollment> out;
    out.reserve(static_cast<std::size_t>(fleet.size()));
    for (std::int64_t d = 0; d < fleet.size(); ++d) {
        const pem::DeviceReading r = fleet.device(d);
        out.push_back({device_kind(r.device_class), r.rating_kw, fleet.e_capacity_j(d)});
    }
    return out;
}

EmulatorReport run_emulator(const pem::FleetVppOptions& fleet,
                            std::uint64_t seed,
                            core::ThreadPool* pool,
                            const EmulatorOptions& options,
                            const std::function<void(const EmulatorReport&)>& on_step) {
    core::require_valid(options, "emulate");
    return Emulator(fleet, seed, pool, options).run(on_step);
}

}  // namespace packetgrid::net
