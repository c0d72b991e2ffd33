// SPDX-License-Identifier: MIT
// The paper's AGC experiment (Fig. 4) end to end through `packetgrid run`: the full
// scenario, 75 simulated minutes (about 3 s of wall time).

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

#include "packetgrid/sim/csv_reader.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;

struct Series {
    std::map<std::string, std::vector<double>> col;
    const std::vector<double>& operator[](const std::string& k) const { return col.at(k); }
};

Series read_csv(const fs::path& p) {
    return Series{packetgrid::sim::read_csv_columns(p)};
}

class PaperAgc : public ::testing::Test {
  protected:
    static void SetUpTestSuite() {
        out_ = fs::temp_directory_path() / ("packetgrid-paper-agc-" + std::to_string(::getpid()));
        fs::remove_all(out_);
        const std::string cmd = packetgrid::testing::cli() + " run " + PACKETGRID_SOURCE_DIR +
                                "/scenarios/paper-agc.toml --out " + out_.string() +
                                " -q >/dev/null 2>&1";
        const int status = std::system(cmd.c_str());
        ok_ = WIFEXITED(status) && WEXITSTATUS(status) == 0;
        if (!ok_) return;
        std::ifstream in(out_ / "summary.json");
        summary_ = nlohmann::json::parse(in);
        ts_ = read_csv(out_ / "timeseries.csv");
    }
    static void TearDownTestSuite() { fs::remove_all(out_); }
    void SetUp() override { ASSERT_TRUE(ok_) << "packetgrid run scenarios/paper-agc.toml failed"; }

    static inline fs::path out_;
    static inline bool ok_ = false;
    static inline nlohmann::json summary_;
    static inline Series ts_;
};

TEST_F(PaperAgc, BatteryChargesAndSaturatesWhenTheEnergyBalanceSays) {
    const auto& b = summary_["vpp"]["battery"];
    ASSERT_TRUE(b["saturated"].get<bool>());
    const double t_sat = b["first_saturation_s"].get<double>();
    EXPECT_GE(t_sat, 33 * 60.0);
    EXPECT_LE(t_sat, 39 * 60.0);
    EXPECT_NEAR(b["soc_max"].get<double>(), 1.0, 1e-9);
    // Energy balance: t_step + ramp-up + headroom / (eta P), with P the battery's mean power
    // over its plateau (minute 10 to saturation) and ramp-up the energy-equivalent delay of
    // the rise (the energy it did not charge while rising, over P); headroom to the 99 % SoC
    // mark that defines saturation (docs/design.md, "Saturation"). The 60 s tolerance covers the
    // plateau's slow drift (the PEM baseline moves the battery's share by ~1.5 MW).
    const auto& t = ts_["t_s"];
    const auto& p = ts_["vpp_battery_p_mw"];
    double sum = 0.0;
    int n = 0;
    for (std::size_t i = 0; i < t.size(); ++i)
        if (t[i] > 600.0 && t[i] < t_sat) sum += p[i], ++n;
    const double plateau = sum / n;
    double deficit_mw_s = 0.0;
    for (std::size_t i = 1; i < t.size(); ++i)
        if (t[i] > 180.0 && t[i] <= 600.0) deficit_mw_s += (plateau - p[i]) * (t[i] - t[i - 1]);
    const double t_ramp = deficit_mw_s / plateau;
    const double headroom_mwh = (0.99 - 0.5) * 45.0;
    const double predicted = 180.0 + t_ramp + headroom_mwh / (0.95 * plateau) * 3600.0;
    EXPECT_NEAR(t_sat, predicted, 60.0) << "plateau " << plateau << " MW, ramp " << t_ramp << " s";
    EXPECT_GT(plateau, 40.0);  // "about 45 MW to the battery"
}

TEST_F(PaperAgc, G2PicksUpTheBatterysShareAfterSaturation) {
    const double t_sat = summary_["vpp"]["battery"]["first_saturation_s"].get<double>();
    const auto& t = ts_["t_s"];
    const auto& g2 = ts_["gen_g2_p_mw"];
    double before = 0.0, after = 0.0;
    for (std::size_t i = 0; i < t.size(); ++i) {
        if (t[i] <= t_sat) before = g2[i];
        if (t[i] <= t_sat + 300.0) after = g2[i];
    }
    EXPECT_GE(before - after, 40.0);
    EXPECT_LE(before - after, 50.0);
    bool logged = false;
    for (const auto& e : summary_["events"])
        logged |= e["kind"] == "agc_limit" && e["unit"] == "battery";
    EXPECT_TRUE(logged) << "the renormalization is logged as an event";
}

TEST_F(PaperAgc, SaturationHitsFrequencyAgain) {
    const double t_sat = summary_["vpp"]["battery"]["first_saturation_s"].get<double>();
    const auto& t = ts_["t_s"];
    const auto& f = ts_["f_coi_hz"];
    double after_step = 0.0, after_sat = 0.0;
    for (std::size_t i = 0; i < t.size(); ++i) {
        const double dev = std::abs(f[i] - 60.0);
        if (t[i] > 180.0 && t[i] <= 300.0) after_step = std::max(after_step, dev);
        if (t[i] > t_sat && t[i] <= t_sat + 120.0) after_sat = std::max(after_sat, dev);
    }
    EXPECT_GT(after_step, 0.0);
    EXPECT_GE(after_sat, 0.5 * after_step);
}

TEST_F(PaperAgc, PemVppTracksItsShare) {
    const auto& v = summary_["vpp"]["pem"];
    EXPECT_LT(v["tracking_rmse_mw"].get<double>(), 0.05 * 5.0);
    EXPECT_LE(v["p_ref_max_mw"].get<double>(), 5.0 + 1e-9);  // never beyond its offer
    EXPECT_GT(v["p_ref_max_mw"].get<double>(), 4.5);
}

TEST_F(PaperAgc, StartsAtSteadyStateAndWritesTheContract) {
    // The fleet's first step may miss its target by up to a packet (5 kW), which moves the
    // frequency by about 5e-6 Hz on this system (~1 mHz per MW over one step).
    EXPECT_NEAR(ts_["f_coi_hz"][0], 60.0, 1e-5);
    EXPECT_NEAR(ts_["ace_int_mw"][0], 0.0, 0.5);  // the fleet's first step moves < 0.5 MW
    for (const char* k : {"frequency", "ace", "generators", "vpp"})
        EXPECT_TRUE(summary_.contains(k)) << k;
    for (const char* k : {"nadir_hz", "zenith_hz", "max_abs_dev_hz", "rms_dev_hz"})
        EXPECT_TRUE(summary_["frequency"].contains(k)) << k;
    EXPECT_EQ(summary_["controller"], "agc");
    EXPECT_TRUE(fs::exists(out_ / "scenario.resolved.toml"));
}

}  // namespace
