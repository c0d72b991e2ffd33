// SPDX-License-Identifier: MIT
// The heat pumps and EV chargers inside a fleet: their quality of service under the opt-out
// alone, the energy books with every class, and the determinism contract.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "packetgrid/core/thread_pool.hpp"
#include "packetgrid/pem/fleet.hpp"
#include "packetgrid/pem/fleet_vpp.hpp"
#include "packetgrid/pem/water_heater.hpp"

namespace packetgrid::pem {
namespace {

FleetOptions heat_pump_fleet(HvacMode mode, std::int64_t n) {
    FleetOptions o;
    HeatPumpOptions h;
    h.count = n;
    h.mode = mode;
    if (mode == HvacMode::kCooling) {
        h.setpoint_mean_f = 75.0;
        // A hot summer day, 78 F at dawn to 97 F in the afternoon.
        o.outdoor_temp_f = {82, 81, 80, 79, 78, 78, 79, 81, 84, 87, 90, 92,
                            94, 95, 96, 97, 97, 96, 94, 91, 88, 86, 84, 83};
    }
    o.heat_pumps.push_back(h);
    o.burn_in_h = 0.0;
    return o;
}

void deny_all(Fleet& f) {
    f.apply_grants(std::vector<std::uint8_t>(f.requests().size(), 0));
}

// With every request denied a house is held by its opt-out alone: a thermostat with the
// compressor's protection. Its air may leave the comfort band only while that protection
// holds the compressor (min_off after a stop, min_on after a start), so by at most its own
// fastest one-step drift times that window plus the step the opt-out needs to see it.
void expect_opt_out_keeps_the_band(HvacMode mode) {
    const FleetOptions o = heat_pump_fleet(mode, 300);
    Fleet f(o, 5, nullptr);
    const double band_k = fahrenheit_delta_to_kelvin(2.0 * o.heat_pumps[0].band_half_width_f);
    const double window_steps =
        std::max(o.heat_pumps[0].min_off_s, o.heat_pumps[0].min_on_s) / o.device_step_s + 1.0;
    std::vector<double> last(static_cast<std::size_t>(f.size()));
    for (std::int64_t d = 0; d < f.size(); ++d)
        last[static_cast<std::size_t>(d)] = f.temperature_f(d);
    double worst_excursion_k = 0.0, fastest_step_k = 0.0;
    std::int64_t optouts = 0, qos = 0;
    for (int k = 0; k < 6 * 1800; ++k) {  // 6 h
        deny_all(f);
        const auto& s = f.advance();
        optouts += s.optout_events;
        qos += s.qos_violations;
        for (std::int64_t d = 0; d < f.size(); ++d) {
            const auto u = static_cast<std::size_t>(d);
            const double t = f.temperature_f(d);
            fastest_step_k =
                std::max(fastest_step_k, fahrenheit_delta_to_kelvin(std::abs(t - last[u])));
            last[u] = t;
            const double z = f.z(d);
            worst_excursion_k = std::max(worst_excursion_k, band_k * std::max(-z, z - 1.0));
        }
    }
    EXPECT_EQ(qos, 0);
    EXPECT_GT(optouts, 300 * 10);  // every house cycled many times on its opt-out
    EXPECT_LE(worst_excursion_k, fastest_step_k * window_steps)
        << "fastest step " << fastest_step_k << " K, window " << window_steps << " steps";
    // And in practice much less than the band: the opt-out acts the step it sees the edge.
    EXPECT_LT(worst_excursion_k, 0.25 * band_k);
}

TEST(HeatPumpFleet, OptOutKeepsHeatedHousesInTheirBand) {
    expect_opt_out_keeps_the_band(HvacMode::kHeating);
}

TEST(HeatPumpFleet, OptOutKeepsCooledHousesInTheirBand) {
    expect_opt_out_keeps_the_band(HvacMode::kCooling);
}

// One charger, every request denied: it idles until its laxity falls below two steps, then
// charges without a break to its energy. Closed form: it starts in the step whose end first
// has T_dep - t - E/(eta P) < 2 dt, delivers E/eta from the grid, and is full by departure.
TEST(EvChargerFleet, ADeniedSessionOptsOutAtItsLaxityAndIsFullByDeparture) {
    FleetOptions o;
    EvChargerOptions g;
    g.count = 1;
    o.ev_chargers.push_back(g);
    o.burn_in_h = 0.0;
    o.start_hour = 16.0;  // before the evening's arrival
    Fleet f(o, 17, nullptr);
    const double dt = o.device_step_s;
    const double charge_w =
        g.power_kw * 1e3 * static_cast<double>(static_cast<float>(g.efficiency));
    int sessions = 0;
    while (sessions < 3) {
        ASSERT_FALSE(f.ev_plugged(0));
        while (!f.ev_plugged(0)) {
            deny_all(f);
            f.advance();
        }
        const EvSession s = f.ev_session(0);
        double grid_j = 0.0, first_on_end_s = -1.0, full_end_s = -1.0;
        while (f.ev_plugged(0)) {
            deny_all(f);
            const double before = f.energy().grid_in_mwh;
            f.advance();
            const double step_j = (f.energy().grid_in_mwh - before) * 3.6e9;
            grid_j += step_j;
            if (step_j > 0 && first_on_end_s < 0) first_on_end_s = f.time_s();
            if (f.ev_plugged(0) && f.mode(0) == Mode::kOff && grid_j > 0 && full_end_s < 0)
                full_end_s = f.time_s();
        }
        const double latest_start_s = s.departure_s - s.energy_j / charge_w;
        // The opt-out is decided at the first step end t with laxity T_dep - t - E/(eta P) < 2
        // dt (the one before had >= 2 dt): charging starts there, so its first step ends in
        // (latest start - dt, latest start].
        EXPECT_GT(first_on_end_s, latest_start_s - dt - 1e-6) << sessions;
        EXPECT_LE(first_on_end_s, latest_start_s + 1e-6) << sessions;
        // Grid energy to 1e-6 relative: the ledger rounds each step to 1 mJ and is read back
        // through MWh doubles; over a session's ~1e4 steps that stays below 1e-3 J of ~1e7 J.
        EXPECT_NEAR(grid_j * g.efficiency, s.energy_j, 1e-6 * s.energy_j) << sessions;
        ++sessions;
    }
    EXPECT_EQ(f.ev_sessions().ended, 3);
    EXPECT_EQ(f.ev_sessions().on_time, 3);
}

FleetOptions mixed_fleet() {
    FleetOptions o;
    WaterHeaterOptions w;
    w.count = 400;
    o.water_heaters.push_back(w);
    BatteryOptions b;
    b.count = 60;
    o.batteries.push_back(b);
    HeatPumpOptions h;
    h.count = 300;
    o.heat_pumps.push_back(h);
    h.count = 100;
    h.mode = HvacMode::kCooling;  // a few cooled (server rooms) on the same cold day
    h.setpoint_mean_f = 66.0;
    h.internal_gain_w = 4000.0;
    o.heat_pumps.push_back(h);
    EvChargerOptions e;
    e.count = 300;
    o.ev_chargers.push_back(e);
    o.start_hour = 17.0;
    o.burn_in_h = 0.0;
    return o;
}

// The books with every class: grid_in = delta S + standby + draws + conversion. The heat
// pumps' standby is computed from the envelope at the step's exact mean air temperature and
// their S from both nodes, so the balance holds only if the ETP step is exact; the EVs'
// draws are their band floor rising and the energy each car takes away. Rounding is 1 mJ
// per device-term, 1e-12 MWh per device-step; 1e-6 MWh is what one mis-booked 2 s of a
// 3.5 kW compressor (2e-6 MWh) would break.
TEST(DeviceClasses, EnergyBalanceClosesWithHeatPumpsAndEvChargers) {
    FleetVppOptions o;
    o.fleet = mixed_fleet();
    FleetVpp vpp(o, 21, nullptr);
    const double e0 = vpp.fleet().last_stats().e_mwh;
    for (int k = 0; k < 4 * 1800; ++k) vpp.step(k < 3600 ? 0.3 : -0.2);  // 4 h, both ways
    const EnergyLedger& l = vpp.fleet().energy();
    const double stored = vpp.fleet().last_stats().e_mwh - e0;
    EXPECT_NEAR(l.grid_in_mwh, stored + l.standby_loss_mwh + l.draw_mwh + l.conversion_loss_mwh,
                1e-6);
    EXPECT_GT(vpp.fleet().ev_sessions().ended +
                  vpp.fleet().class_stats(DeviceClass::kEvCharger).devices_on,
              0);
    // The classes' sums are the fleet's, each in integer units: equal to one unit each.
    double p = 0.0, e = 0.0;
    for (int k = 0; k < kDeviceClasses; ++k) {
        p += vpp.fleet().class_stats(static_cast<DeviceClass>(k)).p_mw;
        e += vpp.fleet().class_stats(static_cast<DeviceClass>(k)).e_mwh;
    }
    EXPECT_NEAR(p, vpp.fleet().last_stats().p_mw, 1e-11);
    EXPECT_NEAR(e, vpp.fleet().last_stats().e_mwh, 1e-11);
    EXPECT_GT(vpp.fleet().class_stats(DeviceClass::kHeatPump).p_mw, 0.0);
}

TEST(DeviceClasses, AMixedFleetIsBitIdenticalForOneAndTwoThreads) {
    FleetVppOptions o;
    o.fleet = mixed_fleet();
    o.fleet.heat_pumps[0].count = 5000;  // more than one 4096-device block per class
    o.fleet.ev_chargers[0].count = 4500;
    o.fleet.burn_in_h = 0.2;
    core::ThreadPool one(1), two(2);
    FleetVpp a(o, 4, &one), b(o, 4, &two);
    a.burn_in();
    b.burn_in();
    for (int k = 0; k < 400; ++k) {
        const double p_ref = 1.5 * std::sin(k / 40.0);
        const auto ra = a.step(p_ref), rb = b.step(p_ref);
        ASSERT_EQ(ra.p_total_mw, rb.p_total_mw) << k;  // bitwise
        ASSERT_EQ(ra.e_mwh, rb.e_mwh) << k;
        ASSERT_EQ(ra.requests, rb.requests) << k;
        ASSERT_EQ(a.fleet().class_stats(DeviceClass::kHeatPump).p_max_mw,
                  b.fleet().class_stats(DeviceClass::kHeatPump).p_max_mw)
            << k;
    }
    EXPECT_EQ(a.fleet().ev_sessions().ended, b.fleet().ev_sessions().ended);
}

}  // namespace
}  // namespace packetgrid::pem
