// SPDX-License-Identifier: MIT
// The paper's MPC experiment (Fig. 5) end to end through `packetgrid demo`, which runs
// paper-agc and paper-mpc on the DC and on the AC grid (about 50 s of wall time) and compares
// them.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "packetgrid/report/figures.hpp"
#include "packetgrid/sim/csv_reader.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;

class PaperMpc : public ::testing::Test {
  protected:
    static void SetUpTestSuite() {
        out_ = fs::temp_directory_path() / ("packetgrid-demo-" + std::to_string(::getpid()));
        fs::remove_all(out_);
        const std::string cmd = packetgrid::testing::cli() + " demo --scenarios " +
                                PACKETGRID_SOURCE_DIR + "/scenarios --out " + out_.string() +
                                " -q >/dev/null 2>&1";
        const int status = std::system(cmd.c_str());
        ok_ = WIFEXITED(status) && WEXITSTATUS(status) == 0;
        if (!ok_) return;
        std::ifstream in(out_ / "paper-mpc" / "summary.json");
        summary_ = nlohmann::json::parse(in);
        std::ifstream cin(out_ / "comparison.json");
        comparison_ = nlohmann::json::parse(cin);
        ts_ = packetgrid::sim::read_csv_columns(out_ / "paper-mpc" / "timeseries.csv");
    }
    static void TearDownTestSuite() { fs::remove_all(out_); }
    void SetUp() override { ASSERT_TRUE(ok_) << "packetgrid demo failed"; }

    // Mean of column `c` over rows with t in [a, b] seconds.
    static double mean(const std::string& c, double a, double b) {
        double sum = 0.0;
        int n = 0;
        for (std::size_t i = 0; i < ts_["t_s"].size(); ++i)
            if (ts_["t_s"][i] >= a && ts_["t_s"][i] <= b) sum += ts_[c][i], ++n;
        return n ? sum / n : std::nan("");
    }
    static inline fs::path out_;
    static inline bool ok_ = false;
    static inline nlohmann::json summary_, comparison_;
    static inline std::map<std::string, std::vector<double>> ts_;
};

TEST_F(PaperMpc, BatteryChargesAtFullPowerThenStepsDownBeforeItFills) {
    // At least 40 MW over minutes 4-12 (the AGC run holds 43.7 MW there).
    EXPECT_GE(mean("vpp_battery_p_mw", 240.0, 720.0), 40.0);
    // The reference starts to come down (0.5 MW below its running peak: more than the
    // minute-to-minute change while it is held) between minutes 10 and 16...
    const auto& t = ts_["t_s"];
    const auto& ref = ts_["vpp_battery_p_ref_mw"];
    double peak = 0.0, turn_s = -1.0;
    for (std::size_t i = 0; i < t.size(); ++i) {
        if (t[i] < 240.0) continue;
        peak = std::max(peak, ref[i]);
        if (ref[i] < peak - 0.5) {
            turn_s = t[i];
            break;
        }
    }
    EXPECT_GE(turn_s, 600.0);
    EXPECT_LE(turn_s, 960.0);
    // ...and keeps stepping down: each later 5-minute mean below the one before, to minute 65.
    for (double a = 960.0; a + 600.0 <= 3900.0; a += 300.0)
        EXPECT_LT(mean("vpp_battery_p_ref_mw", a + 300.0, a + 600.0),
                  mean("vpp_battery_p_ref_mw", a, a + 300.0))
            << "minute " << a / 60.0;
}

// The PEM VPP follows the MPC's references without the dips a packet cohort makes every
// packet length (docs/pem.md, "Packet cohorts"): RMSE over minutes 5-55 at most 0.08 MW.
// With the cohort cap, 12 seeds (the scenario's and 1-11) gave 0.045-0.064 MW, mean 0.054,
// standard deviation 0.007 (0.0500 on the scenario's seed); without it the dips gave 0.11.
// The bound sits 3.7 deviations above that mean (1.25 times the worst seed) and 0.03 MW
// below the dips: another seed's draws do not fail it, the dips coming back do. Most of what
// remains is the tail of the 4.5 MW step at minute 4 and the last cohort's dips after minute
// 40, as the filling fleet's requests slow.
TEST_F(PaperMpc, PemVppTracksItsReferenceWithoutCohortDips) {
    const auto& t = ts_["t_s"];
    double sq = 0.0;
    int n = 0;
    for (std::size_t i = 0; i < t.size(); ++i) {
        if (t[i] < 300.0 || t[i] > 3300.0) continue;
        const double e = ts_["vpp_pem_p_mw"][i] - ts_["vpp_pem_p_ref_mw"][i];
        sq += e * e;
        ++n;
    }
    ASSERT_GT(n, 1000);
    EXPECT_LE(std::sqrt(sq / n), 0.08);
}

TEST_F(PaperMpc, UsesItsHeadroomYetNeitherVppSaturatesBeforeMinute65) {
    const auto& t = ts_["t_s"];
    const auto& soc = ts_["vpp_battery_soc"];
    const auto at65 = std::find_if(t.begin(), t.end(), [](double x) { return x >= 3900.0; });
    ASSERT_NE(at65, t.end());
    const double soc65 = soc[static_cast<std::size_t>(at65 - t.begin())];
    EXPECT_GE((soc65 - 0.5) / 0.5, 0.8) << "soc at minute 65 = " << soc65;
    for (const char* v : {"battery", "pem"}) {
        const auto& s = summary_["vpp"][v]["first_saturation_s"];
        EXPECT_TRUE(s.is_null() || s.get<double>() > 3900.0) << v << ": " << s;
    }
    EXPECT_EQ(summary_["mpc"]["fallbacks"], 0);
    EXPECT_EQ(summary_["mpc"]["solves"], 75);
    // The schedule P_G^r is the case's DC OPF, which for synth161 is its dispatch (dc_opf_test).
    EXPECT_EQ(summary_["mpc"]["schedule"], "dc_opf");
    EXPECT_NEAR(summary_["mpc"]["schedule_mw"]["g2"].get<double>(), 150.0, 1e-4);
}

// The demo runs both experiments again on the AC phasor grid (GENROU machines with SEXS and
// TGOV1, renewables holding their voltage, loads at constant power and impedance): the
// paper's bars hold there too (measured: AGC saturates at 36.9 min; MPC not before 66.2 min,
// its reference coming down at 11.0 min), with every bus voltage in 0.95-1.05 pu (measured
// 0.9625-1.0200).
TEST_F(PaperMpc, TheAcGridKeepsBothExperimentsBarsAndItsVoltages) {
    const auto& agc = comparison_["paper-agc-ac"];
    const auto& mpc = comparison_["paper-mpc-ac"];
    EXPECT_EQ(agc["grid_model"], "ac");
    const double agc_sat = agc["first_saturation_s"]["battery"].get<double>();
    EXPECT_GE(agc_sat, 33.0 * 60.0);
    EXPECT_LE(agc_sat, 39.0 * 60.0);
    const auto& mpc_sat = mpc["first_saturation_s"]["battery"];
    EXPECT_TRUE(mpc_sat.is_null() || mpc_sat.get<double>() > 65.0 * 60.0) << mpc_sat;
    const double turn = mpc["turn_down_s"]["battery"].get<double>();
    EXPECT_GE(turn, 10.0 * 60.0);
    EXPECT_LE(turn, 16.0 * 60.0);
    for (const auto* run : {&agc, &mpc}) {
        EXPECT_GE((*run)["vm_min_pu"].get<double>(), 0.95);
        EXPECT_LE((*run)["vm_max_pu"].get<double>(), 1.05);
    }
}

TEST_F(PaperMpc, G2NeverMovesFasterThanItsRampLimit) {
    // 20 MW/min = 1/3 MW/s on g2's set-point between any two rows (2 s apart), plus 1e-6 MW
    // for the CSV's six decimals.
    const auto& t = ts_["t_s"];
    const auto& p = ts_["gen_g2_p_ref_mw"];
    for (std::size_t i = 1; i < t.size(); ++i)
        ASSERT_LE(std::abs(p[i] - p[i - 1]), 20.0 / 60.0 * (t[i] - t[i - 1]) + 1e-5) << t[i];
}

TEST_F(PaperMpc, FrequencyAfterMinute30IsCalmerThanUnderAgc) {
    const double mpc = comparison_["paper-mpc"]["max_abs_df_after_30_min_hz"];
    const double agc = comparison_["paper-agc"]["max_abs_df_after_30_min_hz"];
    EXPECT_LT(mpc, agc);
    // The AGC run's battery saturates near minute 36, the MPC's not before minute 65.
    EXPECT_LT(comparison_["paper-agc"]["first_saturation_s"]["battery"].get<double>(), 2400.0);
    EXPECT_TRUE(fs::exists(out_ / "comparison.md"));
    // The overlaid figure is drawn whenever gnuplot is there (CI installs it).
    if (packetgrid::report::gnuplot_available()) {
        EXPECT_GT(fs::file_size(out_ / "comparison.png"), 10000u);
    }
}

}  // namespace
