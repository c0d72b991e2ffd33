// SPDX-License-Identifier: MIT
#include "packetgrid/net/detail/api_channel.hpp"

#include <nlohmann/json.hpp>

#include "packetgrid/net/detail/web_assets.hpp"

namespace packetgrid::net::detail {

ReferenceOutcome ApiChannel::set_reference(const std::string& vpp, double p_ref_mw) {
    const int k = hub_index(*parts_.hubs, vpp);
    if (k < 0) return ReferenceOutcome::kNoSuchVpp;
    GridVpp* grid = (*parts_.hubs)[static_cast<std::size_t>(k)].grid;
    if (grid == nullptr) return ReferenceOutcome::kShard;
    if (grid->lockstep()) return ReferenceOutcome::kLockstep;
    Replies none;  // online, a reference is latched for the next period: nothing to answer
    grid->reference(-1, p_ref_mw, parts_.clock->now_s(), none);
    parts_.feed->add_event(
        {{"t_s", parts_.clock->now_s()},
         {"kind", "operator"},
         {"command", {{"command", "reference"}, {"vpp", vpp}, {"p_ref_mw", p_ref_mw}}},
         {"applied", true}});
    return ReferenceOutcome::kApplied;
}

bool ApiChannel::check_command(const std::string& command, std::string* why) {
    return !parts_.check_command || parts_.check_command(command, why);
}

std::size_t ApiChannel::forward_control(const std::string& command) {
    return parts_.grid ? parts_.grid->forward_control(command) : 0;
}

std::optional<std::string> ApiChannel::web_file(std::string_view name) {
    return detail::web_file(name, parts_.web_root);
}

}  // namespace packetgrid::net::detail
