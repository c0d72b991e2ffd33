// SPDX-License-Identifier: MIT
#include "packetgrid/pem/fleet.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/pem/fleet_vpp.hpp"

namespace packetgrid::pem {
namespace {

FleetOptions small_fleet(std::int64_t heaters, std::int64_t batteries) {
    FleetOptions o;
    if (heaters > 0) {
        WaterHeaterOptions w;
        w.count = heaters;
        o.water_heaters.push_back(w);
    }
    if (batteries > 0) {
        BatteryOptions b;
        b.count = batteries;
        o.batteries.push_back(b);
    }
    o.burn_in_h = 0.0;
    return o;
}

// Idle batteries do not drift, so with every request denied each keeps its z and requests
// as a Bernoulli trial per step with p = 1 - exp(-(mu_c + mu_d) dt): the hazard law of
// docs/pem.md, "Request hazard". Counts per z-bin are sums of independent Bernoullis; the tolerance
// is 5 standard deviations of each sum (false failure < 1e-6 per bin).
TEST(Fleet, EmpiricalRequestRateMatchesTheHazardLaw) {
    const FleetOptions o = small_fleet(0, 2000);
    Fleet f(o, 11, nullptr);
    const double dt = o.device_step_s, mttr = o.pem.effective_mttr_s();
    const double zs = 0.5;  // (0.5 - 0.1) / (0.9 - 0.1)
    std::map<int, double> expected, variance;
    std::map<int, std::int64_t> observed, observed_charge;
    std::map<int, double> expected_charge;
    const int steps = 3000;
    f.advance();
    for (int k = 0; k < steps; ++k) {
        for (std::int64_t d = 0; d < f.size(); ++d) {
            const double z = f.z(d);
            const double mc = charge_hazard_per_s(z, zs, mttr),
                         md = discharge_hazard_per_s(z, zs, mttr);
            const double p = request_probability(mc + md, dt);
            const int bin = static_cast<int>(z * 10);
            expected[bin] += p;
            variance[bin] += p * (1 - p);
            expected_charge[bin] += p * mc / (mc + md);
        }
        f.apply_grants(std::vector<std::uint8_t>(f.requests().size(), 0));
        f.advance();
        for (const auto& r : f.requests()) {
            const int bin = static_cast<int>(f.z(r.device) * 10);
            ++observed[bin];
            if (r.power_kw > 0) ++observed_charge[bin];
        }
    }
    ASSERT_GE(expected.size(), 5u);
    for (const auto& [bin, e] : expected) {
        EXPECT_NEAR(double(observed[bin]), e, 5 * std::sqrt(variance[bin]) + 1) << "z bin " << bin;
        // The direction split is binomial given the requests: sd <= sqrt(n)/2.
        EXPECT_NEAR(double(observed_charge[bin]), expected_charge[bin], 2.5 * std::sqrt(e) + 1)
            << bin;
    }
}

// Watches the opt-out invariants after every step of a VPP run.
struct OptOutWatch {
    explicit OptOutWatch(std::int64_t n) : entered_s(static_cast<std::size_t>(n), -1) {}
    std::int64_t outside_without_optout = 0, episodes = 0;
    double longest_closed_episode_s = 0;
    std::vector<double> entered_s;

    void run(FleetVpp& vpp, double hours, double p_ref_mw) {
        const Fleet& f = vpp.fleet();
        const auto steps = static_cast<int>(hours * 3600 / f.device_step_s());
        for (int k = 0; k < steps; ++k) {
            vpp.step(p_ref_mw);
            for (std::int64_t d = 0; d < f.size(); ++d) {
                const Mode m = f.mode(d);
                const bool out = m == Mode::kOptOutOn || m == Mode::kOptOutOff;
                const double z = f.z(d);
                if ((z < 0 || z > 1) && !out) ++outside_without_optout;
                auto& e = entered_s[static_cast<std::size_t>(d)];
                if (out && e < 0) {
                    e = f.time_s();
                    ++episodes;
                } else if (!out && e >= 0) {
                    longest_closed_episode_s = std::max(longest_closed_episode_s, f.time_s() - e);
                    e = -1;
                }
            }
        }
    }
};

TEST(Fleet, NoDeviceLeavesItsBandUnlessOptedOutAndEveryOneComesBack) {
    // A reference far above what the fleet can do grants every charge request, pushing tanks
    // and batteries to their ceilings; one far below denies them, letting tanks fall to their
    // floors; a neutral reference then lets every device return.
    FleetVppOptions o;
    o.fleet = small_fleet(300, 100);
    FleetVpp vpp(o, 5, nullptr);
    OptOutWatch w(vpp.fleet().size());
    w.run(vpp, 3.0, +50.0);
    const auto up_episodes = w.episodes;
    EXPECT_GT(up_episodes, 50);
    w.run(vpp, 3.0, -50.0);
    EXPECT_GT(w.episodes, up_episodes + 50);
    w.run(vpp, 8.0, 0.0);
    EXPECT_EQ(w.outside_without_optout, 0);
    EXPECT_EQ(vpp.report().qos_violations, 0);
    // Every device that opted out during the two extreme phases has come back: the slowest
    // return is a tank forced off at its ceiling cooling 2 F (0.24 kWh) on standby loss alone,
    // 35 W, about 7 h; with the day's draws it is much faster. So nothing still out at the end
    // may have entered more than 7 h before it, and no closed episode lasted longer.
    const double end_s = vpp.fleet().time_s();
    for (double e : w.entered_s) EXPECT_TRUE(e < 0 || end_s - e < 7 * 3600.0) << e;
    EXPECT_LT(w.longest_closed_episode_s, 7 * 3600.0);
}

TEST(Fleet, EnergyBalanceCloses) {
    FleetVppOptions o;
    o.fleet = small_fleet(500, 100);
    FleetVpp vpp(o, 9, nullptr);
    const double e0 = vpp.fleet().last_stats().e_mwh;
    double metered_mwh = 0.0;
    const double dt_h = vpp.fleet().device_step_s() / 3600.0;
    for (int k = 0; k < 5400; ++k) {  // 3 h with a reference that moves both ways
        const auto& r = vpp.step(k < 2700 ? 0.4 : -0.3);
        metered_mwh += r.p_total_mw * dt_h;
    }
    const EnergyLedger& l = vpp.fleet().energy();
    const double stored = vpp.fleet().last_stats().e_mwh - e0;
    // Every term is summed in double precision over 6e5 device-steps of ~1e-6 MWh; rounding
    // stays below 1e-12 MWh per device-step, so 1e-6 MWh is a generous bound that a single
    // mis-booked packet (4.5 kW x 2 s = 2.5e-6 MWh) would still break.
    EXPECT_NEAR(l.grid_in_mwh, stored + l.standby_loss_mwh + l.draw_mwh + l.conversion_loss_mwh,
                1e-6);
    EXPECT_NEAR(metered_mwh, l.grid_in_mwh, 1e-6);
    EXPECT_GT(l.draw_mwh, 0.0);
    EXPECT_GT(l.standby_loss_mwh, 0.0);
    EXPECT_GT(l.conversion_loss_mwh, 0.0);
}

TEST(Fleet, ResultsAreIdenticalForAnyThreadCount) {
    FleetVppOptions o;
    o.fleet = small_fleet(9000, 1500);  // several 4096-device blocks
    o.fleet.burn_in_h = 0.5;
    core::ThreadPool one(1), two(2), three(3);
    FleetVpp a(o, 3, &one), b(o, 3, &two), c(o, 3, &three);
    a.burn_in();
    b.burn_in();
    c.burn_in();
    for (int k = 0; k < 600; ++k) {
        const double p_ref = 2.0 * std::sin(k / 50.0);
        const auto ra = a.step(p_ref), rb = b.step(p_ref), rc = c.step(p_ref);
        ASSERT_EQ(ra.p_total_mw, rb.p_total_mw) << k;  // bitwise, not approximately
        ASSERT_EQ(ra.e_mwh, rb.e_mwh) << k;
        ASSERT_EQ(ra.p_base_mw, rb.p_base_mw) << k;
        ASSERT_EQ(ra.grants, rb.grants) << k;
        ASSERT_EQ(ra.p_total_mw, rc.p_total_mw) << k;
        ASSERT_EQ(ra.e_mwh, rc.e_mwh) << k;
    }
}

// The emulator's status reports are the devices' records: recording must not change the
// fleet, and the records summed in any order and split must give its statistics bit for
// bit, which is what the VPP server and its shards do.
TEST(Fleet, DeviceRecordsSumToTheFleetsStatisticsBitForBit) {
    FleetVppOptions o;
    o.fleet = small_fleet(5000, 300);  // two water-heater blocks, one battery block
    o.fleet.burn_in_h = 0.5;
    core::ThreadPool pool(2);
    // The emulator's way: its own fleet and a coordinator standing in for the VPP's.
    FleetVpp plain(o, 5, &pool);
    Fleet f(o.fleet, 5, &pool);
    Coordinator coordinator(o.coordinator, 5, f.packet_steps(), f.device_step_s());
    f.record_devices(true);
    plain.burn_in();
    burn_in_fleet(f, coordinator, o, f.burn_in_steps());
    std::vector<std::uint8_t> granted;
    for (int k = 0; k < 300; ++k) {
        const double p_ref = 0.5 * std::sin(k / 40.0);
        const auto a = plain.step(p_ref);
        const auto b = step_fleet(f, coordinator, p_ref, false, o.offer_mw, granted);
        ASSERT_EQ(a.p_total_mw, b.p_total_mw) << k;
        ASSERT_EQ(a.p_ch_max_mw, b.p_ch_max_mw) << k;
        // The devices' records added in reverse order, split in two halves summed apart
        // (as shards would), give the fleet's own statistics bit for bit: the sums are
        // integers.
        StepSums low, high;
        for (std::int64_t d = f.size() - 1; d >= 0; --d)
            (d % 2 == 0 ? low : high).add(f.device_records()[static_cast<std::size_t>(d)]);
        StepSums total = high;
        total.add(low);
        FleetStepStats s;
        set_stats_from_sums(total, &s);
        const FleetStepStats& want = f.last_stats();
        ASSERT_EQ(s.p_mw, want.p_mw) << k;
        ASSERT_EQ(s.p_base_mw, want.p_base_mw) << k;
        ASSERT_EQ(s.e_mwh, want.e_mwh) << k;
        ASSERT_EQ(s.p_max_mw, want.p_max_mw) << k;
        ASSERT_EQ(s.p_min_mw, want.p_min_mw) << k;
        ASSERT_EQ(s.ramp_up_mw_per_s, want.ramp_up_mw_per_s) << k;
        ASSERT_EQ(s.ramp_down_mw_per_s, want.ramp_down_mw_per_s) << k;
        ASSERT_EQ(s.devices_on, want.devices_on) << k;
        ASSERT_EQ(s.opted_out, want.opted_out) << k;
        ASSERT_EQ(s.optout_events, want.optout_events) << k;
    }
}

TEST(Fleet, RefusesAnEmptyFleetAndAPacketNotAMultipleOfTheStep) {
    FleetOptions o;
    EXPECT_THROW(Fleet(o, 1, nullptr), core::ConfigError);
    o = small_fleet(10, 0);
    o.pem.packet_s = 181.0;
    EXPECT_THROW(Fleet(o, 1, nullptr), core::ConfigError);
    o.pem.packet_s = -180.0;
    EXPECT_THROW(Fleet(o, 1, nullptr), core::ConfigError);
}

}  // namespace
}  // namespace packetgrid::pem
