// SPDX-License-Identifier: MIT
// The phasor solver against what others computed: ANDES on the modified Kundur system,
// PSS/E on a three-bus GENROU + ESAC1A + TGOV1 system, and the classical swing equation's
// closed form on a machine against an infinite bus.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/grid/psse_raw_reader.hpp"
#include "packetgrid/phasor/dynamic_models.hpp"
#include "packetgrid/phasor/transient_simulation.hpp"
#include "packetgrid/sim/csv_reader.hpp"
#include "test_support.hpp"

namespace pg = packetgrid;
using pg::phasor::TransientSimulation;

namespace {

struct Trajectory {
    std::vector<double> t;
    std::vector<std::vector<double>> omega, vm, delta;  // [machine or bus][sample]
};

Trajectory simulate(TransientSimulation& sim, double tf) {
    Trajectory tr;
    tr.omega.resize(static_cast<std::size_t>(sim.machine_count()));
    tr.delta.resize(static_cast<std::size_t>(sim.machine_count()));
    tr.vm.resize(static_cast<std::size_t>(sim.bus_count()));
    auto sample = [&] {
        tr.t.push_back(sim.time_s());
        for (int m = 0; m < sim.machine_count(); ++m) {
            tr.omega[static_cast<std::size_t>(m)].push_back(sim.omega_pu(m));
            tr.delta[static_cast<std::size_t>(m)].push_back(sim.delta_rad(m));
        }
        for (int b = 0; b < sim.bus_count(); ++b)
            tr.vm[static_cast<std::size_t>(b)].push_back(sim.vm_pu(b));
    };
    sample();
    sim.advance_to(tf, sample);
    return tr;
}

// Linear interpolation of a sampled trajectory at t (after an event, the post-event row).
double at(const std::vector<double>& ts, const std::vector<double>& xs, double t) {
    const auto it = std::upper_bound(ts.begin(), ts.end(), t);
    if (it == ts.begin()) return xs.front();
    if (it == ts.end()) return xs.back();
    const auto j = static_cast<std::size_t>(it - ts.begin());
    const double a = (t - ts[j - 1]) / (ts[j] - ts[j - 1]);
    return xs[j - 1] * (1.0 - a) + xs[j] * a;
}

}  // namespace

// ANDES (implicit trapezoid, 1/30 s, Newton to 1e-4) on kundur.raw + kundur_full.dyr, the
// second 8-9 circuit opened at 2 s, loads as constant impedance. The bars are ten times
// tighter than the (1e-4 pu speed, 1e-3 pu voltage); we measured 5.2e-7 and 5.1e-6.
// The residual is ANDES's time grid, which after the event runs 1e-4 s behind ours (it
// steps to 1.9999, 2.0 and 2.0001 s), and its looser Newton tolerance.
TEST(PhasorValidation, KundurMatchesAndesSpeedsAndVoltages) {
    PG_REQUIRE_SHARED_CASES(cases);
    const auto raw = pg::grid::read_psse_raw(cases / "andes/kundur.raw");
    const auto models = pg::phasor::bind_dynamic_models(
        raw.c, pg::phasor::read_dyr(cases / "andes/kundur_full.dyr"));
    pg::phasor::TransientOptions o;
    o.step_s = 1.0 / 30.0;
    TransientSimulation sim(raw.c, models, o);
    const Trajectory mine = simulate(sim, 10.0);
    const auto ref = pg::sim::read_csv_columns(cases / "dynamics/andes_kundur_full_trajectory.csv");
    const std::vector<double>& t = ref.at("Time [s]");
    double worst_omega = 0.0, worst_v = 0.0;
    for (std::size_t k = 0; k < t.size(); ++k) {
        if (std::abs(t[k] - 2.0) < 2e-4) continue;  // ANDES's pre/post-event rows at 2 s
        for (int m = 0; m < 4; ++m)
            worst_omega = std::max(
                worst_omega, std::abs(ref.at("omega GENROU " + std::to_string(m + 1))[k] -
                                      at(mine.t, mine.omega[static_cast<std::size_t>(m)], t[k])));
        for (int b = 0; b < 10; ++b)
            worst_v =
                std::max(worst_v, std::abs(ref.at("v Bus " + std::to_string(b + 1))[k] -
                                           at(mine.t, mine.vm[static_cast<std::size_t>(b)], t[k])));
    }
    EXPECT_LT(worst_omega, 1e-5);
    EXPECT_LT(worst_v, 1e-4);
    // ANDES's own regression values at 10 s (tests/test_known_good.py, of a later ANDES
    // that differs from the CSV's by up to 3e-6): within 5e-6.
    const double known[] = {1.002059, 1.001982, 1.001285, 1.001211};
    for (int m = 0; m < 4; ++m) EXPECT_NEAR(sim.omega_pu(m), known[m], 5e-6);
}

// PSS/E's trajectory of the machine at bus 102 (GENROU + ESAC1A + TGOV1 against the
// infinite bus 101), line 101-102 opened at 1 s, every 5 ms over 20 s. The bar is
// 0.05 rad (half the source's own test's); we measured 6.3e-4 rad. PSS/E integrates
// explicitly with its own network solution, so its trajectory is not ours bit for bit; the
// bar we assert, 5e-3 rad, is eight times what we measured.
TEST(PhasorValidation, ThreeBusGenrouEsac1aTgov1MatchesPsse) {
    PG_REQUIRE_SHARED_CASES(cases);
    const auto dir = cases / "dynamics/psse_tgov1";
    const auto raw = pg::grid::read_psse_raw(dir / "ThreeBusMulti.raw");
    const auto models =
        pg::phasor::bind_dynamic_models(raw.c, pg::phasor::read_dyr(dir / "ThreeBus_TGOV1.dyr"));
    pg::phasor::TransientOptions o;
    o.step_s = 0.005;
    TransientSimulation sim(raw.c, models, o);
    pg::phasor::Event trip;
    trip.kind = pg::phasor::Event::Kind::kTripBranch;
    trip.t_s = 1.0;
    trip.branch = 0;  // 101-102 '1'
    sim.add_event(trip);
    const Trajectory mine = simulate(sim, 20.0);
    const auto ref = pg::testing::read_numeric_csv(dir / "TEST_TGOV1.csv");
    double worst = 0.0;
    for (const auto& row : ref) {
        const double d = at(mine.t, mine.delta[1], row[0]) - at(mine.t, mine.delta[0], row[0]);
        worst = std::max(worst, std::abs(d - row[1] * std::numbers::pi / 180.0));
    }
    EXPECT_LT(worst, 5e-3);
}

// A classical machine (H = 3 s, D = 0, x'd = 0.3) against an infinite bus through a strong
// line and a weak parallel one; tripping the weak one moves the equilibrium slightly, and
// the linearized swing equation predicts an undamped oscillation about the new angle
// delta1 with period 2 pi / sqrt(omega_s Ks / 2H), Ks = P cos(delta1) / sin(delta1), and
// amplitude delta1 - delta0. A 2 % change of reactance keeps the nonlinearity's effect on
// the period below 0.1 %, and the trapezoidal rule at 1 ms adds a phase error of
// (omega_n h)^2 / 12 ~ 1e-7; the bars are 0.5 % on the period and 3 % on the amplitude.
TEST(PhasorValidation, ClassicalMachineSwingsAtTheLinearizedFrequency) {
    const std::string raw =
        "0, 100.00, 33, 0, 0, 60.00 / smib\nt\nt\n"
        "1,'INF', 138.0, 3, 1, 1, 1, 1.00, 0.0, 1.1, 0.9, 1.1, 0.9\n"
        "2,'GEN', 138.0, 2, 1, 1, 1, 1.00, 0.0, 1.1, 0.9, 1.1, 0.9\n"
        "0 / END OF BUS DATA\n0 / END OF LOAD DATA\n0 / END OF FIXED SHUNT DATA\n"
        "1,'1', -80.0, 0.0, 999.0, -999.0, 1.0, 0, 100.0, 0.0, 0.0001, 0.0, 0.0, 1.0, 1, 100.0, "
        "999.0, -999.0\n"
        "2,'1', 80.0, 0.0, 999.0, -999.0, 1.0, 0, 100.0, 0.0, 0.3, 0.0, 0.0, 1.0, 1, 100.0, 999.0, "
        "-999.0\n"
        "0 / END OF GENERATOR DATA\n"
        "1, 2,'1', 0.0, 0.2, 0.0, 0, 0, 0, 0, 0, 0, 0, 1\n"
        "1, 2,'2', 0.0, 10.0, 0.0, 0, 0, 0, 0, 0, 0, 0, 1\n"
        "0 / END OF BRANCH DATA\n0 / END OF TRANSFORMER DATA\nQ\n";
    const auto c = pg::grid::parse_psse_raw(raw, "smib.raw").c;
    const auto models = pg::phasor::bind_dynamic_models(
        c, pg::phasor::parse_dyr("1 'GENCLS' 1 0.0 0.0 /\n2 'GENCLS' 1 3.0 0.0 /\n", "smib.dyr"));
    pg::phasor::TransientOptions o;
    o.step_s = 1e-3;
    TransientSimulation sim(c, models, o);
    pg::phasor::Event trip;
    trip.kind = pg::phasor::Event::Kind::kTripBranch;
    trip.t_s = 0.1;
    trip.branch = 1;
    sim.add_event(trip);
    const double delta0 = sim.delta_rad(1) - sim.delta_rad(0);
    const Trajectory tr = simulate(sim, 6.0);
    std::vector<double> d(tr.t.size());
    for (std::size_t k = 0; k < d.size(); ++k) d[k] = tr.delta[1][k] - tr.delta[0][k];
    double lo = 1e9, hi = -1e9;
    std::vector<double> peaks;
    for (std::size_t k = 1; k + 1 < d.size(); ++k) {
        lo = std::min(lo, d[k]);
        hi = std::max(hi, d[k]);
        if (d[k] > d[k - 1] && d[k] >= d[k + 1] && tr.t[k] > 0.2) peaks.push_back(tr.t[k]);
    }
    ASSERT_GE(peaks.size(), 3u);
    const double period = (peaks.back() - peaks.front()) / static_cast<double>(peaks.size() - 1);
    const double delta1 = 0.5 * (lo + hi);
    const double p = 0.8;  // pu on the machine base (100 MVA)
    const double ks = p * std::cos(delta1) / std::sin(delta1);
    const double omega_n = std::sqrt(2.0 * std::numbers::pi * 60.0 * ks / (2.0 * 3.0));
    EXPECT_NEAR(period, 2.0 * std::numbers::pi / omega_n, 5e-3 * period);
    EXPECT_NEAR(0.5 * (hi - lo), delta1 - delta0, 0.03 * (delta1 - delta0));
    EXPECT_GT(delta1, delta0);
}

TEST(PhasorValidation, NpccStartsInSteadyStateAndRidesThroughAFault) {
    PG_REQUIRE_SHARED_CASES(cases);
    const auto raw = pg::grid::read_psse_raw(cases / "andes/npcc.raw");
    const auto models =
        pg::phasor::bind_dynamic_models(raw.c, pg::phasor::read_dyr(cases / "andes/npcc_full.dyr"));
    ASSERT_EQ(models.plants.size(), 48u);
    pg::phasor::TransientOptions o;
    o.step_s = 1.0 / 120.0;
    TransientSimulation sim(raw.c, models, o);  // throws unless every derivative is ~0
    sim.advance_to(1.0);
    for (int m = 0; m < sim.machine_count(); ++m) EXPECT_NEAR(sim.omega_pu(m), 1.0, 1e-9);
    pg::phasor::Event on;
    on.kind = pg::phasor::Event::Kind::kFaultOn;
    on.t_s = 1.5;
    on.bus = 0;
    on.x_pu = 0.01;
    pg::phasor::Event off = on;
    off.kind = pg::phasor::Event::Kind::kFaultOff;
    off.t_s = 1.6;
    sim.add_event(on);
    sim.add_event(off);
    sim.advance_to(5.0);
    for (int m = 0; m < sim.machine_count(); ++m) EXPECT_NEAR(sim.omega_pu(m), 1.0, 0.01);
    EXPECT_EQ(sim.stats().events, 2);
}

TEST(PhasorErrors, AnInitialPointOutsideAGovernorLimitIsNamed) {
    PG_REQUIRE_SHARED_CASES(cases);
    const auto dir = cases / "dynamics/psse_tgov1";
    const auto raw = pg::grid::read_psse_raw(dir / "ThreeBusMulti.raw");
    // VMAX 0.5 pu on a machine loaded to 1.0 pu.
    const auto models = pg::phasor::bind_dynamic_models(
        raw.c, pg::phasor::parse_dyr("101 'GENCLS' 1 0.0 0.0 /\n"
                                     "102 'GENROU' 1 8.0 0.03 0.4 0.05 6.175 0.05 1.8 1.7 0.3 "
                                     "0.55 0.25 0.2 0.0 1.0 /\n"
                                     "102 'TGOV1' 1 0.05 0.2 0.5 0.1 0.3 0.8 0 /\n",
                                     "lim.dyr"));
    try {
        TransientSimulation sim(raw.c, models, {});
        FAIL() << "no error";
    } catch (const pg::core::ConfigError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("machine 102_1 (DYR line 3): its initial TGOV1 valve position = 1"),
                  std::string::npos)
            << m;
        EXPECT_NE(m.find("[0.1, 0.5]"), std::string::npos) << m;
    }
}

TEST(PhasorErrors, ANewtonFailureNamesTheTimeAndTheEquation) {
    PG_REQUIRE_SHARED_CASES(cases);
    const auto dir = cases / "dynamics/psse_tgov1";
    const auto raw = pg::grid::read_psse_raw(dir / "ThreeBusMulti.raw");
    const auto models =
        pg::phasor::bind_dynamic_models(raw.c, pg::phasor::read_dyr(dir / "ThreeBus_TGOV1.dyr"));
    pg::phasor::TransientOptions o;
    o.max_newton_iterations = 3;  // too few for the step after a fault
    TransientSimulation sim(raw.c, models, o);
    pg::phasor::Event on;
    on.kind = pg::phasor::Event::Kind::kFaultOn;
    on.t_s = 0.5;
    on.bus = 2;
    on.x_pu = 1e-4;
    sim.add_event(on);
    try {
        sim.advance_to(2.0);
        FAIL() << "no error";
    } catch (const pg::core::SolverError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find("Newton's method did not converge at t = 0.5"), std::string::npos) << m;
        EXPECT_NE(m.find("largest mismatch"), std::string::npos) << m;
        EXPECT_NE(m.find(" in "), std::string::npos) << m;
    }
}
