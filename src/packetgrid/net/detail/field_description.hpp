// SPDX-License-Identifier: MIT
#pragma once
// Internal to the net module: the dashboard's field description, GET /assets/fields.json
// (docs/dashboard.md, "What it shows"). The page builds its columns and its VPP table from it
// rather than from a copy of the names: the VPP report's fields (the grid's live samples
// carry those marked live), a VPP's fields as the server shows it (/api/state), and the hub's
// counters, each with its unit and a line of documentation, made from their field lists.

#include <string>

namespace packetgrid::net::detail {

/// {"report": [{key, unit, doc, live, timeseries}], "hub": [{key, unit, doc}],
///  "counters": [{key, doc}]}, in the lists' order.
std::string field_description_json();

}  // namespace packetgrid::net::detail
