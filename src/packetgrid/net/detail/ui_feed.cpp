// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/ui_feed.hpp"

#include "packetgrid/net/grid_protocol.hpp"

namespace packetgrid::net::detail {

using json = nlohmann::ordered_json;

namespace {

std::size_t size_as_text(const json& j) {
    return j.dump(-1, ' ', false, json::error_handler_t::replace).size();
}

template <class Values>
json array_of(const Values& values) {
    json a = json::array();
    for (const auto& v : values) a.push_back(v.value);
    return a;
}

// Appends `v`, then drops the oldest until at most `max_count` values of at most
// `max_bytes` in all remain.
template <class Values, class Value>
void keep_newest(
    Values& values, std::size_t& bytes, Value v, std::size_t max_count, std::size_t max_bytes) {
    bytes += v.bytes;
    values.push_back(std::move(v));
    while (!values.empty() && (values.size() > max_count || bytes > max_bytes)) {
        bytes -= values.front().bytes;
        values.pop_front();
    }
}

}  // namespace

void UiFeed::add_grid_sample(std::string_view sample_json) {
    json sample = json::parse(sample_json, nullptr, false);
    if (!sample.is_object()) return;  // checked by parse_grid_message; never trusted here
    if (const auto e = sample.find("events"); e != sample.end()) {
        if (e->is_array())
            for (auto& entry : *e) add_event(std::move(entry));
        sample.erase("events");
    }
    const std::size_t bytes = size_as_text(sample);
    keep_newest(samples_, sample_bytes_, Sized{std::move(sample), bytes}, kMaxPendingSamples,
                kMaxPendingSampleBytes);
}

void UiFeed::add_event(json entry) {
    const std::size_t bytes = size_as_text(entry);
    // The grid side's events are refused over the limit (parse_grid_message); the server's
    // own never come near it.
    if (bytes > kMaxLiveEventBytes) return;
    keep_newest(events_, event_bytes_, Sized{entry, bytes}, kMaxEvents, kMaxEventLogBytes);
    keep_newest(new_events_, new_event_bytes_, Sized{std::move(entry), bytes}, kMaxEvents,
                kMaxEventLogBytes);
}

std::string UiFeed::take_frame(json view) {
    json frame{{"type", "ui"}};
    frame.update(view);
    frame["grid"] = array_of(samples_);
    frame["events"] = array_of(new_events_);
    drop_pending();
    return frame.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string UiFeed::hello_frame(std::string_view role) const {
    json frame{{"type", "ui_hello"}, {"role", role}, {"period_ms", 100}};
    frame["events"] = array_of(events_);
    return frame.dump(-1, ' ', false, json::error_handler_t::replace);
}

}  // namespace packetgrid::net::detail
