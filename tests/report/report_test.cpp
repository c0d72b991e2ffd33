// SPDX-License-Identifier: MIT
// The report module (src/packetgrid/report): the figures it has gnuplot draw, checked by what
// it writes (which files, each a PNG of the size asked for) and by what it says when gnuplot
// is missing or fails (an error or a warning, never a crash or an exception), not by pixels.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "packetgrid/report/figures.hpp"
#include "packetgrid/report/run_figures.hpp"
#include "packetgrid/sim/output_dir.hpp"
#include "packetgrid/sim/scenario.hpp"
#include "test_support.hpp"

namespace {

namespace fs = std::filesystem;
namespace report = packetgrid::report;
namespace sim = packetgrid::sim;
using packetgrid::testing::slurp;

// PATH for the length of a test, set back when it ends: where gnuplot is looked for.
class PathForTest {
  public:
    explicit PathForTest(const std::string& path) : saved_(std::getenv("PATH")) {
        setenv("PATH", path.c_str(), 1);
    }
    ~PathForTest() { setenv("PATH", saved_.c_str(), 1); }

  private:
    std::string saved_;
};

class Report : public ::testing::Test {
  protected:
    void SetUp() override {
        dir_ = packetgrid::testing::temp_dir(
            "pg-report-" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }

    // A timeseries.csv with every column the run's figures read: paper-agc's two VPPs (the
    // PEM fleet's power split into two kinds of device), one machine and the frequency, an
    // hour at one row a minute.
    fs::path write_csv() const {
        const fs::path csv = dir_ / "timeseries.csv";
        std::ofstream f(csv);
        f << "t_s,f_coi_hz,gen_g2_p_mw";
        for (const char* v : {"pem", "battery"})
            for (const char* c : {"p_mw", "p_ref_mw", "soc"}) f << ",vpp_" << v << "_" << c;
        f << ",vpp_pem_water_heater_p_mw,vpp_pem_battery_p_mw\n";
        for (int i = 0; i <= 60; ++i) {
            const double x = i / 60.0;
            f << 60 * i << "," << 60.0 - 0.01 * x << "," << 150 + 5 * x;
            for (int v = 0; v < 2; ++v) f << "," << 4 * x << "," << 4.2 * x << "," << 0.5 + 0.3 * x;
            f << "," << 3 * x << "," << x << "\n";
        }
        return csv;
    }
    // The summary.json fields the figures read.
    static nlohmann::ordered_json summary() {
        nlohmann::ordered_json s;
        s["generators"]["g2"]["p_initial_mw"] = 150.0;
        s["vpp"]["pem"]["classes"] = {{"water_heater", {}}, {"battery", {}}};
        s["vpp"]["battery"] = nlohmann::ordered_json::object();
        return s;
    }
    // A folder on PATH with a gnuplot that reads its script and fails with status 3.
    fs::path failing_gnuplot_dir() const {
        const fs::path bin = dir_ / "fake-bin";
        fs::create_directories(bin);
        std::ofstream(bin / "gnuplot") << "#!/bin/sh\ncat >/dev/null\necho 'cannot plot' >&2\n"
                                          "exit 3\n";
        fs::permissions(bin / "gnuplot", fs::perms::owner_all);
        return bin;
    }
    std::vector<std::string> pngs_in(const fs::path& d) const {
        std::vector<std::string> names;
        for (const auto& e : fs::directory_iterator(d))
            if (e.path().extension() == ".png") names.push_back(e.path().filename().string());
        std::sort(names.begin(), names.end());
        return names;
    }
    fs::path dir_;
};

// Width and height from a PNG's IHDR chunk; {0, 0} if the file is not a PNG.
std::pair<int, int> png_size(const fs::path& file) {
    const std::string b = slurp(file);
    if (b.size() < 24 || b.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0 || b.compare(12, 4, "IHDR"))
        return {0, 0};
    auto be32 = [&](std::size_t at) {
        int v = 0;
        for (std::size_t i = 0; i < 4; ++i) v = v * 256 + static_cast<unsigned char>(b[at + i]);
        return v;
    };
    return {be32(16), be32(20)};
}

#define PG_REQUIRE_GNUPLOT()                                                          \
    if (!report::gnuplot_available()) {                                               \
        if (std::getenv("PACKETGRID_REQUIRE_CASES"))                                  \
            FAIL() << "gnuplot is required in CI (tools/install-deps.sh) but absent"; \
        GTEST_SKIP() << "gnuplot not installed";                                      \
    }

TEST_F(Report, GnuplotIsLookedForOnThePath) {
    {
        const PathForTest nowhere((dir_ / "empty").string());
        EXPECT_FALSE(report::gnuplot_available());
    }
    const PathForTest fake(failing_gnuplot_dir().string());
    EXPECT_TRUE(report::gnuplot_available());
}

TEST_F(Report, ATrackingFigureIsAPngOfTheSizeAskedFor) {
    PG_REQUIRE_GNUPLOT();
    const fs::path png = dir_ / "it's here" / "tracking.png";  // a quote in the path
    fs::create_directories(png.parent_path());
    std::string error = "untouched";
    ASSERT_TRUE(
        report::write_vpp_tracking_figure(write_csv(), "pem", png, "pem's 'tracking'", &error))
        << error;
    EXPECT_EQ(error, "untouched");
    EXPECT_EQ(png_size(png), (std::pair{1200, 800}));
}

TEST_F(Report, EachFigureHasItsOwnSize) {
    PG_REQUIRE_GNUPLOT();
    const fs::path csv = write_csv();
    std::string error;
    ASSERT_TRUE(report::write_class_power_figure(csv, "pem", {"water_heater", "battery"},
                                                 dir_ / "classes.png", "classes", &error))
        << error;
    EXPECT_EQ(png_size(dir_ / "classes.png"), (std::pair{1200, 500}));
    report::PaperPanels panels;
    panels.title = "panels";
    panels.machines = {"g2"};
    panels.initial_mw = {150.0};
    ASSERT_TRUE(report::write_paper_panels_figure(csv, panels, dir_ / "panels.png", &error))
        << error;
    EXPECT_EQ(png_size(dir_ / "panels.png"), (std::pair{1400, 1000}));
    ASSERT_TRUE(report::write_comparison_figure({{"AGC", csv}, {"MPC", csv}}, {},
                                                dir_ / "comparison.png", &error))
        << error;
    EXPECT_EQ(png_size(dir_ / "comparison.png"), (std::pair{1400, 1200}));
}

TEST_F(Report, WithoutGnuplotAFigureIsAnErrorNotACrash) {
    const PathForTest nowhere((dir_ / "empty").string());
    std::string error;
    EXPECT_FALSE(
        report::write_vpp_tracking_figure(write_csv(), "pem", dir_ / "t.png", "t", &error));
    EXPECT_NE(error.find("gnuplot"), std::string::npos) << error;
    EXPECT_FALSE(fs::exists(dir_ / "t.png"));
    // No error string to fill: still no crash.
    EXPECT_FALSE(
        report::write_vpp_tracking_figure(write_csv(), "pem", dir_ / "t.png", "t", nullptr));
}

TEST_F(Report, AGnuplotThatFailsIsReportedWithItsExitStatus) {
    const PathForTest fake(failing_gnuplot_dir().string() + ":/usr/bin:/bin");
    std::string error;
    EXPECT_FALSE(
        report::write_vpp_tracking_figure(write_csv(), "pem", dir_ / "t.png", "t", &error));
    EXPECT_EQ(error, "gnuplot failed (exit status 3)");
}

TEST_F(Report, ATransientFigureWithoutMachinesIsRefused) {
    std::string error;
    EXPECT_FALSE(report::write_tds_figure(write_csv(), {}, {1}, dir_ / "tds.png", "tds", &error));
    EXPECT_EQ(error, "no machines to draw");
    EXPECT_FALSE(fs::exists(dir_ / "tds.png"));
}

// paper-agc's run: the paper's four panels (a grid, a battery and a PEM fleet), each VPP's
// tracking figure, and the fleet's power by kind of device, staged beside the run's files
// and in place once the output folder commits.
TEST_F(Report, ARunsFiguresAreCommittedWithItsFiles) {
    PG_REQUIRE_GNUPLOT();
    const sim::Scenario sc = sim::load_scenario(packetgrid::testing::scenario("paper-agc.toml"));
    const fs::path csv = write_csv(), out_dir = dir_ / "out";
    {
        sim::OutputDir out(out_dir);
        report::write_run_figures(sc, summary(), csv, out);
        EXPECT_TRUE(pngs_in(out_dir).empty()) << "a figure in place before the commit";
        out.commit();
    }
    EXPECT_EQ(pngs_in(out_dir),
              (std::vector<std::string>{"paper_panels.png", "vpp_battery_tracking.png",
                                        "vpp_pem_classes.png", "vpp_pem_tracking.png"}));
    EXPECT_EQ(png_size(out_dir / "paper_panels.png"), (std::pair{1400, 1000}));
}

TEST_F(Report, WithoutGnuplotARunsFiguresAreOneWarningAndNoFile) {
    const sim::Scenario sc = sim::load_scenario(packetgrid::testing::scenario("paper-agc.toml"));
    const fs::path csv = write_csv(), out_dir = dir_ / "out";
    const PathForTest nowhere((dir_ / "empty").string());
    sim::OutputDir out(out_dir);
    ::testing::internal::CaptureStderr();
    EXPECT_NO_THROW(report::write_run_figures(sc, summary(), csv, out));
    const std::string said = ::testing::internal::GetCapturedStderr();
    out.commit();
    EXPECT_EQ(said, "warning: gnuplot not found; figures not written\n");
    EXPECT_TRUE(pngs_in(out_dir).empty());
}

TEST_F(Report, AFailingGnuplotIsAWarningPerFigureAndTheRunStands) {
    const sim::Scenario sc = sim::load_scenario(packetgrid::testing::scenario("paper-agc.toml"));
    const fs::path csv = write_csv(), out_dir = dir_ / "out";
    const PathForTest fake(failing_gnuplot_dir().string() + ":/usr/bin:/bin");
    sim::OutputDir out(out_dir);
    ::testing::internal::CaptureStderr();
    EXPECT_NO_THROW(report::write_run_figures(sc, summary(), csv, out));
    const std::string said = ::testing::internal::GetCapturedStderr();
    EXPECT_NO_THROW(out.commit());
    for (const char* name : {"paper_panels.png", "vpp_battery_tracking.png", "vpp_pem_tracking.png",
                             "vpp_pem_classes.png"})
        EXPECT_NE(said.find(std::string("warning: figure ") + name +
                            " not written: gnuplot failed (exit status 3)"),
                  std::string::npos)
            << said;
    EXPECT_TRUE(pngs_in(out_dir).empty());
}

// A real gnuplot that fails midway (a column the CSV lacks) has already created its output
// file; the figure's writer removes it, so a run's folder never holds an empty PNG beside
// the warning.
TEST_F(Report, AFigureThatFailsLeavesNoFileBehind) {
    PG_REQUIRE_GNUPLOT();
    std::string error;
    EXPECT_FALSE(
        report::write_vpp_tracking_figure(write_csv(), "no_such_vpp", dir_ / "t.png", "t", &error));
    EXPECT_FALSE(fs::exists(dir_ / "t.png"));
}

// A gnuplot that exits before reading its whole script (missing, or dying at start) makes
// the script's write a write to a closed pipe; in a process that does not ignore SIGPIPE
// (the CLI does not) that signal would kill the caller. A script larger than a pipe holds
// (64 KiB) makes the write reach the closed pipe every time; the writer must return false
// with gnuplot's status, in a child that keeps SIGPIPE's default action.
TEST_F(Report, AGnuplotThatExitsUnreadKillsNoOne) {
    const fs::path bin = dir_ / "quitting-bin";
    fs::create_directories(bin);
    std::ofstream(bin / "gnuplot") << "#!/bin/sh\nexit 3\n";
    fs::permissions(bin / "gnuplot", fs::perms::owner_all);
    const fs::path csv = write_csv();
    const PathForTest quitting(bin.string() + ":/usr/bin:/bin");
    EXPECT_EXIT(
        {
            std::string error;
            const bool written = report::write_vpp_tracking_figure(
                csv, "pem", dir_ / "t.png", std::string(200000, 'x'), &error);
            std::exit(!written && error == "gnuplot failed (exit status 3)" ? 0 : 1);
        },
        ::testing::ExitedWithCode(0), "");
}

}  // namespace
