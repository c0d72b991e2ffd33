// SPDX-License-Identifier: MIT
// The durable state's file (docs/security.md, "Durable state"): one server holds it at a time,
// an empty file is no fresh start, and every value restored from it is checked against the
// bounds live input has: a damaged or edited file is refused, naming the row and the value.
#include "packetgrid/net/detail/state_store.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "packetgrid/core/errors.hpp"
#include "test_support.hpp"

namespace packetgrid::net::detail {
namespace {

namespace fs = std::filesystem;

// A state with one device (7 of 'pem', a battery with a packet running) and the hub's row.
fs::path good_state(const std::string& name) {
    const fs::path dir = testing::temp_dir(name);
    fs::create_directories(dir);
    const fs::path file = dir / "state.db";
    StateStore store(file);
    DurableHub hub;
    hub.p_ref_mw = 1.5;
    hub.counters.grants = 3;
    DurableDevice d;
    d.id = 7;
    d.kind = DeviceKind::kBattery;
    d.rating_kw = 5.0;
    d.e_cap_j = 13.0 * 3.6e6;
    d.last_seq = 12;
    d.has_seq = true;
    d.packet = true;
    d.packet_start_s = 10.0;
    d.packet_end_s = 190.0;
    hub.devices.push_back(d);
    store.write({{"pem", hub}}, TimeBase{1.7e9, 1.0}, 1.7e9 + 20.0);
    return file;
}

// The message of the IoError that loading `file` throws, or "" if it loads.
std::string load_error(const fs::path& file) {
    try {
        StateStore(file).load(TimeBase{1.7e9 + 30.0, 1.0});
    } catch (const core::IoError& e) {
        return e.what();
    }
    return {};
}

struct Tampered {
    const char* sql;   // run on the good state
    const char* says;  // what the refusal must name: the row, the key and the value
};

class StateStoreTamper : public ::testing::TestWithParam<Tampered> {};

TEST_P(StateStoreTamper, AValueOutsideTheBoundsOfLiveInputIsRefusedOnLoad) {
    const fs::path file = good_state("pg-state-tamper");
    ASSERT_EQ(load_error(file), "");
    {
        SqliteDb db(file);
        db.exec(GetParam().sql);
    }
    const std::string why = load_error(file);
    EXPECT_NE(why.find(file.string()), std::string::npos) << why;
    EXPECT_NE(why.find(GetParam().says), std::string::npos) << why;
    fs::remove_all(file.parent_path());
}

// The probe's values (finding 17) and their neighbours: each is what no hello, sequence
// number, reference or count can be.
INSTANTIATE_TEST_SUITE_P(
    Probe,
    StateStoreTamper,
    ::testing::Values(
        Tampered{"UPDATE devices SET rating_kw = 1e300",
                 "device 7 of 'pem': rating_kw = 1e+300 is not in [0.001, 10000]"},
        Tampered{"UPDATE devices SET rating_kw = 'five'", "device 7 of 'pem': rating_kw is not"},
        Tampered{"UPDATE devices SET e_cap_j = -1", "device 7 of 'pem': e_cap_j = -1"},
        Tampered{"UPDATE devices SET last_seq = -1", "device 7 of 'pem': last_seq = -1"},
        Tampered{"UPDATE devices SET last_seq = 9007199254740993",
                 "last_seq = 9007199254740993 is not in [0, 9007199254740992]"},
        Tampered{"UPDATE devices SET last_seq = 1.5", "last_seq is not an integer"},
        Tampered{"UPDATE devices SET kind = 9", "device 7 of 'pem': kind = 9"},
        Tampered{"UPDATE devices SET has_seq = 2", "has_seq = 2"},
        Tampered{"UPDATE devices SET id = -1", "a device of 'pem': id = -1"},
        Tampered{"UPDATE devices SET packet_end_wall = packet_start_wall - 1", "its packet ends"},
        Tampered{"UPDATE devices SET packet_start_wall = 1e999", "packet_start_wall = inf"},
        Tampered{"UPDATE hubs SET p_ref_mw = 1e999", "VPP 'pem': p_ref_mw = inf"},
        Tampered{"UPDATE hubs SET p_ref_mw = -2e5", "VPP 'pem': p_ref_mw = -200000"},
        Tampered{"UPDATE hubs SET counters = json_set(counters, '$.grants', -5)",
                 "VPP 'pem': counter grants = -5 is not a count"},
        Tampered{"UPDATE hubs SET counters = json_set(counters, '$.errors_by_code[0]', -1)",
                 "counter errors_by_code[0] = -1"},
        Tampered{"UPDATE hubs SET counters = 'not json'", "the counters are not a JSON object"}));

TEST(StateStore, AnEmptyFileIsAnErrorNotAFreshStart) {
    const fs::path dir = testing::temp_dir("pg-state-empty");
    fs::create_directories(dir);
    const fs::path file = dir / "state.db";
    std::ofstream(file).close();  // 0 bytes: a state no server wrote
    const std::string why = load_error(file);
    EXPECT_NE(why.find(file.string()), std::string::npos) << why;
    EXPECT_NE(why.find("empty (0 bytes)"), std::string::npos) << why;
    EXPECT_EQ(fs::file_size(file), 0u);  // left as it was
    fs::remove_all(dir);
}

TEST(StateStore, ASecondHolderOfTheFileIsRefused) {
    const fs::path file = good_state("pg-state-lock");
    {
        StateStore first(file);
        const std::string why = load_error(file);
        EXPECT_NE(why.find("in use by another server"), std::string::npos) << why;
        EXPECT_EQ(first.load(TimeBase{1.7e9 + 30.0, 1.0}).hubs.at("pem").devices.size(), 1u);
    }
    EXPECT_EQ(load_error(file), "");  // released with its holder
    fs::remove_all(file.parent_path());
}

TEST(StateStore, AFileDeletedOrReplacedUnderItsHolderIsNoticed) {
    const fs::path file = good_state("pg-state-moved");
    StateStore store(file);
    EXPECT_EQ(store.moved_away(), "");
    EXPECT_EQ(store.cannot_write(), "");
    fs::remove(file);
    EXPECT_EQ(store.moved_away(), "was deleted");
    EXPECT_EQ(store.cannot_write(), "the state file was deleted");
    std::ofstream(file) << "another file";
    EXPECT_EQ(store.moved_away(), "was replaced by another file");
    fs::remove_all(file.parent_path());
}

}  // namespace
}  // namespace packetgrid::net::detail
