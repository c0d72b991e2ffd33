// SPDX-License-Identifier: MIT
// VppPort, the one place where signs turn (docs/design.md, "Signs"): a VPP works
// consumption-positive; the grid takes its injection generation-positive; AGC shares are
// generation-positive; the MPC plans in the VPP's own sign.
#include "packetgrid/sim/detail/vpp_port.hpp"

#include <gtest/gtest.h>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/grid/matpower_reader.hpp"
#include "test_support.hpp"

namespace packetgrid::sim::detail {
namespace {

// A VPP that reports what it is told to.
class FixedVpp final : public pem::Vpp {
  public:
    explicit FixedVpp(pem::VirtualBatteryReport r, double period_s = 2.0)
        : report_(r), period_s_(period_s) {}
    double period_s() const override { return period_s_; }
    const pem::VirtualBatteryReport& step(double p_ref_mw) override {
        last_ref_mw = p_ref_mw;
        report_.p_ref_mw = p_ref_mw;
        return report_;
    }
    const pem::VirtualBatteryReport& report() const override { return report_; }
    std::int64_t devices() const override { return 10; }
    double last_ref_mw = 0.0;

  private:
    pem::VirtualBatteryReport report_;
    double period_s_;
};

pem::VirtualBatteryReport charging() {
    pem::VirtualBatteryReport r;
    r.p_mw = 3.0;  // regulation power, charging
    r.p_base_mw = 2.0;
    r.p_total_mw = 5.0;
    r.e_mwh = 4.0;
    r.e_capacity_mwh = 10.0;
    r.p_ch_max_mw = 6.0;
    r.p_dis_max_mw = 1.5;
    r.ramp_ch_mw_per_s = 0.1;
    r.ramp_dis_mw_per_s = 0.4;
    return r;
}

VppSpec spec(VppKind kind) {
    VppSpec s;
    s.kind = kind;
    s.buses = {6, 17};
    s.vpp.offer_mw = 5.0;
    return s;
}

const core::SimTime kTick = core::SimTime::from_seconds(0.01);

TEST(VppPort, AsAnAgcParticipantItIsGenerationPositive) {
    const VppSpec s = spec(VppKind::kFleet);
    VppPort port(s, std::make_unique<FixedVpp>(charging()), 1, kTick);
    const auto a = port.agc_state();
    EXPECT_EQ(a.previous_mw, -3.0);  // charging 3 MW is -3 MW of generation
    EXPECT_EQ(a.lower_mw, -6.0);     // it can charge (take) up to 6 MW
    EXPECT_EQ(a.upper_mw, 1.5);      // and discharge (give) up to 1.5 MW
    EXPECT_EQ(a.ramp_mw_per_s, 0.4);
    port.follow_agc_share(-2.5);          // the AGC asks for 2.5 MW less generation
    EXPECT_EQ(port.reference_mw(), 2.5);  // so the VPP charges 2.5 MW
}

TEST(VppPort, AsTheMpcsVppItKeepsItsSignAndPlansFleetsBelowTheirLimits) {
    const VppSpec fleet = spec(VppKind::kFleet), battery = spec(VppKind::kBattery);
    VppPort f(fleet, std::make_unique<FixedVpp>(charging()), 1, kTick);
    VppPort b(battery, std::make_unique<FixedVpp>(charging()), 1, kTick);
    const auto sf = f.mpc_state(0.9), sb = b.mpc_state(0.9);
    EXPECT_EQ(sf.p_mw, 3.0);
    EXPECT_EQ(sf.e_min_mwh, 0.0);
    EXPECT_EQ(sf.e_max_mwh, 10.0);
    EXPECT_DOUBLE_EQ(sf.p_ch_max_mw, 0.9 * 6.0);
    EXPECT_DOUBLE_EQ(sf.p_dis_max_mw, 0.9 * 1.5);
    EXPECT_EQ(sb.p_ch_max_mw, 6.0);  // a battery's limits are hard: planned in full
    f.set_reference_mw(-1.0);        // a plan's P_ch - P_dis is the reference as it is
    EXPECT_EQ(f.reference_mw(), -1.0);
}

TEST(VppPort, OnTheGridItInjectsMinusItsPowerAndItsBaselineLeavesTheForecast) {
    grid::Case c = grid::read_matpower(testing::source_dir() / "data/cases/synth161.m");
    const VppSpec s = spec(VppKind::kFleet);
    VppPort port(s, std::make_unique<FixedVpp>(charging()), 1, kTick);
    Eigen::VectorXd inj = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(c.buses.size()));
    port.add_baseline(inj, c);
    EXPECT_DOUBLE_EQ(inj[c.bus_index(6)], -1.0);  // 2 MW of baseline over two buses
    EXPECT_DOUBLE_EQ(inj[c.bus_index(17)], -1.0);
    EXPECT_DOUBLE_EQ(inj.sum(), -2.0);
    const control::MpcVpp m = port.mpc_vpp(c);
    EXPECT_EQ(m.buses, (std::vector<int>{c.bus_index(6), c.bus_index(17)}));
    EXPECT_EQ(m.rating_mw, 5.0);  // a fleet's offer
    EXPECT_EQ(m.eta_ch, 1.0);     // a PEM fleet maps onto Eq. (1) with efficiency 1
}

TEST(VppPort, StepsOnItsOwnSignalWithoutAGridAndOnItsReferenceWithOne) {
    VppSpec s = spec(VppKind::kFleet);
    s.reference.points = {{0.0, 0.7}};
    auto vpp = std::make_unique<FixedVpp>(charging());
    FixedVpp* raw = vpp.get();
    VppPort port(s, std::move(vpp), 1, kTick);
    port.set_reference_mw(-3.0);
    port.step(0.0, nullptr);  // no grid: the scenario's reference signal
    EXPECT_DOUBLE_EQ(raw->last_ref_mw, 0.7);
    EXPECT_EQ(port.period_ticks(), 200);  // 2 s of 10 ms steps
}

TEST(VppPort, RefusesAPeriodThatIsNotAWholeNumberOfSteps) {
    const VppSpec s = spec(VppKind::kFleet);
    EXPECT_THROW(VppPort(s, std::make_unique<FixedVpp>(charging(), 0.015), 1, kTick),
                 core::ConfigError);
}

}  // namespace
}  // namespace packetgrid::sim::detail
