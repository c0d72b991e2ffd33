// SPDX-License-Identifier: MIT
// The VPP report's one field list (pem::VirtualBatteryReport::fields) is what the grid
// protocol carries, what the bridge quantizes and what the dashboard's field description
// lists: every field, each read back exactly, with the flags the list gives it.
#include <gtest/gtest.h>

#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "packetgrid/net/bridge.hpp"
#include "packetgrid/net/detail/field_description.hpp"
#include "packetgrid/net/grid_protocol.hpp"

namespace packetgrid::net {
namespace {

using Report = pem::VirtualBatteryReport;

// A report whose every field holds a value of its own (k + 0.25 for the k-th real field, k
// for a count), none of them a multiple of the bridge's quantum below.
Report distinct_report() {
    Report r;
    int k = 1;
    Report::fields([&](const char*, auto member, const pem::ReportFieldInfo&) {
        using T = std::remove_reference_t<decltype(r.*member)>;
        r.*member = std::is_floating_point_v<T> ? static_cast<T>(k + 0.25) : static_cast<T>(k);
        ++k;
    });
    return r;
}

TEST(ReportFields, TheGridProtocolCarriesEveryFieldExactly) {
    const Report sent = distinct_report();
    const std::string text = encode_vpp_state("pem", 7, sent, 2);
    const auto j = nlohmann::json::parse(text);
    GridServerMessage m;
    std::string why;
    ASSERT_TRUE(parse_grid_server_message(text, &m, &why)) << why;
    std::size_t fields = 0;
    Report::fields([&](const char* key, auto member, const pem::ReportFieldInfo&) {
        ++fields;
        EXPECT_TRUE(j["report"].contains(key)) << key;
        EXPECT_EQ(m.report.*member, sent.*member) << key;
    });
    EXPECT_EQ(j["report"].size(), fields);  // nothing the list does not name
}

TEST(ReportFields, TheBridgeQuantizesTheFieldsInMwAndMwhAlone) {
    const Report sent = distinct_report();
    const auto j = nlohmann::json::parse(
        quantize_grid_message(encode_vpp_state("pem", 7, sent), /*quantum_mw=*/1.0));
    Report::fields([&](const char* key, auto member, const pem::ReportFieldInfo& info) {
        const double was = static_cast<double>(sent.*member);
        const double now = j["report"][key].get<double>();
        const std::string unit = info.unit;
        if (unit == "MW" || unit == "MWh")
            EXPECT_EQ(now, std::round(was)) << key;
        else
            EXPECT_EQ(now, was) << key;
    });
}

TEST(ReportFields, TheDashboardsDescriptionListsEveryFieldWithItsFlags) {
    const auto d = nlohmann::json::parse(detail::field_description_json());
    std::size_t i = 0;
    Report::fields([&](const char* key, auto, const pem::ReportFieldInfo& info) {
        ASSERT_LT(i, d["report"].size());
        const auto& f = d["report"][i++];
        EXPECT_EQ(f["key"], key);
        EXPECT_EQ(f["unit"], info.unit);
        EXPECT_EQ(f["doc"], info.doc);
        EXPECT_EQ(f["live"], info.live);
        EXPECT_EQ(f["timeseries"], info.timeseries_decimals != pem::ReportFieldInfo::kNotRecorded);
    });
    EXPECT_EQ(d["report"].size(), i);
    // A VPP's fields as /api/state shows them, and the hub's counters, are described too.
    std::set<std::string> hub;
    std::map<std::string, int> decimals;
    for (const auto& f : d["hub"]) {
        hub.insert(f["key"].get<std::string>());
        decimals[f["key"].get<std::string>()] = f["decimals"].get<int>();
    }
    EXPECT_TRUE(hub.count("p_mw") && hub.count("soc") && hub.count("devices_online"));
    // Counts as they are, quantities (a power that is exactly 0 too) to three decimals.
    EXPECT_EQ(decimals["p_mw"], 3);
    EXPECT_EQ(decimals["soc"], 3);
    EXPECT_EQ(decimals["devices_online"], 0);
    EXPECT_GT(d["counters"].size(), 10u);
}

}  // namespace
}  // namespace packetgrid::net
