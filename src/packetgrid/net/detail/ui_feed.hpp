// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: what the dashboard's live stream (/ws/ui) carries
// (docs/dashboard.md, "The live stream"). Every 100 ms the server sends each open stream one
// frame: its own view of each VPP and its health, the grid process's samples that came since
// the last frame (batched: about two at the grid side's 20 Hz), and the event log's new
// entries. A stream that opens first gets the event log so far.

#include <cstdint>
#include <deque>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace packetgrid::net::detail {

class UiFeed {
  public:
    /// Frames' grid samples at most (a frame carries those since the last; more would mean
    /// the network thread fell seconds behind: the oldest go).
    static constexpr std::size_t kMaxPendingSamples = 256;
    /// Event log entries kept for a stream that opens later.
    static constexpr std::size_t kMaxEvents = 500;
    /// The log's bytes at most (the oldest go): a stream's hello carries all of it, and must
    /// stay far under the bytes a connection may have queued (4 MiB by default).
    static constexpr std::size_t kMaxEventLogBytes = 1u << 20;
    /// The pending samples' bytes at most, so that a frame stays under the same cap.
    static constexpr std::size_t kMaxPendingSampleBytes = 1u << 20;

    /// A grid process's live sample (grid_protocol.hpp: a JSON object with t_s); its
    /// "events" join the event log.
    void add_grid_sample(std::string_view sample_json);
    /// An event the server itself logs (an operator's reference, say): `entry` has t_s and
    /// kind.
    void add_event(nlohmann::ordered_json entry);
    /// This tick's frame around `server_view` ({"t_s", "vpp", "server"}); takes the samples
    /// and events that came since the last frame.
    std::string take_frame(nlohmann::ordered_json server_view);
    /// The first frame of a stream opened by a principal of role `role`.
    std::string hello_frame(std::string_view role) const;
    /// Forgets the samples and events not yet in a frame (no stream is open; the events
    /// stay in the log for the next hello).
    void drop_pending() {
        samples_.clear();
        new_events_.clear();
        sample_bytes_ = new_event_bytes_ = 0;
    }

  private:
    /// A JSON value with its size as text.
    struct Sized {
        nlohmann::ordered_json value;
        std::size_t bytes = 0;
    };
    std::deque<Sized> samples_, new_events_, events_;
    std::size_t sample_bytes_ = 0, new_event_bytes_ = 0, event_bytes_ = 0;
};

}  // namespace packetgrid::net::detail
