// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/ui_feed.hpp"

namespace packetgrid::net::detail {

using json = nlohmann::ordered_json;

void UiFeed::add_grid_sample(std::string_view sample_json) {
    json sample = json::parse(sample_json, nullptr, false);
    if (!sample.is_object()) return;  // checked by parse_grid_message; never trusted here
    if (const auto e = sample.find("events"); e != sample.end()) {
        if (e->is_array())
            for (auto& entry : *e) add_event(std::move(entry));
        sample.erase("events");
    }
    if (samples_.size() >= kMaxPendingSamples) samples_.erase(samples_.begin());
    samples_.push_back(std::move(sample));
}

void UiFeed::add_event(json entry) {
    events_.push_back(entry);
    if (events_.size() > kMaxEvents) events_.pop_front();
    if (new_events_.size() < kMaxEvents) new_events_.push_back(std::move(entry));
}

std::string UiFeed::take_frame(json view) {
    json frame{{"type", "ui"}};
    frame.update(view);
    frame["grid"] = std::move(samples_);
    frame["events"] = std::move(new_events_);
    samples_.clear();
    new_events_.clear();
    return frame.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string UiFeed::hello_frame(std::string_view role) const {
    json frame{{"type", "ui_hello"}, {"role", role}, {"period_ms", 100}};
    frame["events"] = json::array();
    for (const auto& e : events_) frame["events"].push_back(e);
    return frame.dump(-1, ' ', false, json::error_handler_t::replace);
}

}  // namespace packetgrid::net::detail
