// SPDX-License-Identifier: MIT
#include "packetgrid/report/figures.hpp"

#include <pthread.h>
#include <sys/wait.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <sstream>
#include <type_traits>

namespace packetgrid::report {

namespace {

// gnuplot strings are single-quoted; a quote inside is doubled.
std::string quoted(const std::string& s) {
    std::string out = "'";
    for (char c : s) {
        out += c;
        if (c == '\'') out += '\'';
    }
    return out + "'";
}

// A gnuplot that exits before reading its whole script (missing, or dying at start) turns
// the script's write into a write to a closed pipe, and SIGPIPE would kill the caller (the
// CLI does not ignore it). Blocked in this thread while the script is written, the write
// fails with EPIPE instead; a signal left pending is taken before the mask is restored, so
// it is never delivered later (the thread-safe way, signal(7)).
class SigpipeBlocked {
  public:
    SigpipeBlocked() {
        sigemptyset(&pipe_);
        sigaddset(&pipe_, SIGPIPE);
        pthread_sigmask(SIG_BLOCK, &pipe_, &saved_);
    }
    ~SigpipeBlocked() {
        const timespec now = {0, 0};
        while (sigtimedwait(&pipe_, nullptr, &now) > 0) {
        }
        pthread_sigmask(SIG_SETMASK, &saved_, nullptr);
    }
    SigpipeBlocked(const SigpipeBlocked&) = delete;
    SigpipeBlocked& operator=(const SigpipeBlocked&) = delete;

  private:
    sigset_t pipe_ = {};
    sigset_t saved_ = {};
};

// Runs the script; on any failure the half-drawn (often empty) PNG is removed, so a run's
// output never holds a figure that failed beside the warning that says so.
bool run_gnuplot(const std::string& script, const std::filesystem::path& png, std::string* error) {
    // Started before SIGPIPE is blocked: gnuplot inherits our signal mask, not the block.
    std::FILE* p = popen("gnuplot 2>&1", "w");
    if (p == nullptr) {
        if (error) *error = "cannot start gnuplot";
        return false;
    }
    bool written = false;
    int status = -1;
    {
        const SigpipeBlocked blocked;
        written =
            std::fwrite(script.data(), 1, script.size(), p) == script.size() && std::fflush(p) == 0;
        status = pclose(p);
    }
    if (status == 0 && written) return true;
    std::error_code ignored;
    std::filesystem::remove(png, ignored);
    if (error)
        *error = status != 0
                     ? "gnuplot failed (exit status " + std::to_string(WEXITSTATUS(status)) + ")"
                     : std::string("gnuplot stopped reading its script");
    return false;
}

}  // namespace

bool gnuplot_available() {
    return std::system("command -v gnuplot >/dev/null 2>&1") == 0;
}

bool write_vpp_tracking_figure(const std::filesystem::path& csv,
                               const std::string& vpp,
                               const std::filesystem::path& png,
                               const std::string& title,
                               std::string* error) {
    const std::string c = "vpp_" + vpp + "_";
    std::ostringstream s;
    s << "set terminal pngcairo size 1200,800 font 'Sans,10' noenhanced\n"
      << "set output " << quoted(png.string()) << "\n"
      << "set datafile separator ','\nset datafile columnheaders\n"
      << "set multiplot layout 2,1 title " << quoted(title) << "\n"
      << "set grid\nset key top right\nset lmargin 10\n"
      << "set ylabel 'regulation power (MW)'\n"
      << "plot " << quoted(csv.string()) << " using ($1/60):(column('" << c << "p_ref_mw'))"
      << " with lines lw 2 lc rgb '#d62728' title 'reference P_ref', "
      << "'' using ($1/60):(column('" << c << "p_mw')) with lines lw 1 lc rgb '#1f77b4'"
      << " title 'fleet P - P_base'\n"
      << "set ylabel 'state of charge'\nset xlabel 'time (min)'\nset yrange [0:1]\n"
      << "plot " << quoted(csv.string()) << " using ($1/60):(column('" << c << "soc'))"
      << " with lines lw 2 lc rgb '#2ca02c' title 'SoC (S / capacity)'\n"
      << "unset multiplot\n";
    return run_gnuplot(s.str(), png, error);
}

bool write_tds_figure(const std::filesystem::path& csv,
                      const std::vector<std::string>& machines,
                      const std::vector<int>& buses,
                      const std::filesystem::path& png,
                      const std::string& title,
                      std::string* error) {
    if (machines.empty()) {
        if (error) *error = "no machines to draw";
        return false;
    }
    const std::string data = quoted(csv.string());
    auto label = [](const auto& item) {
        if constexpr (std::is_same_v<std::decay_t<decltype(item)>, int>)
            return "bus " + std::to_string(item);
        else
            return std::string(item);
    };
    auto lines = [&](const std::string& first, const auto& items, auto column) {
        std::string out = "plot ";
        for (std::size_t i = 0; i < items.size(); ++i) {
            out += (i == 0 ? first : std::string("''")) + " using 1:(" + column(items[i]) +
                   ") with lines lw 1 title " + quoted(label(items[i]));
            out += i + 1 < items.size() ? ", " : "\n";
        }
        return out;
    };
    const std::string ref = "column('" + machines.front() + "_delta_deg')";
    std::ostringstream s;
    s << "set terminal pngcairo size 1200,1000 font 'Sans,10' noenhanced\n"
      << "set output " << quoted(png.string()) << "\n"
      << "set datafile separator ','\nset datafile columnheaders\n"
      << "set multiplot layout 3,1 title " << quoted(title) << "\n"
      << "set grid\nset key outside right\nset lmargin 12\n"
      << "set ylabel 'angle - " << machines.front() << " (deg)'\n"
      << lines(data, machines,
               [&](const std::string& m) { return "column('" + m + "_delta_deg')-" + ref; })
      << "set ylabel 'speed (pu)'\n"
      << lines(data, machines, [](const std::string& m) { return "column('" + m + "_omega_pu')"; })
      << "set ylabel 'voltage (pu)'\nset xlabel 'time (s)'\n"
      << lines(data, buses, [](int b) { return "column('bus_" + std::to_string(b) + "_vm_pu')"; })
      << "unset multiplot\n";
    return run_gnuplot(s.str(), png, error);
}

bool write_class_power_figure(const std::filesystem::path& csv,
                              const std::string& vpp,
                              const std::vector<std::string>& classes,
                              const std::filesystem::path& png,
                              const std::string& title,
                              std::string* error) {
    static const char* const kColours[] = {"#1f77b4", "#2ca02c", "#d62728", "#9467bd"};
    std::ostringstream s;
    s << "set terminal pngcairo size 1200,500 font 'Sans,10' noenhanced\n"
      << "set output " << quoted(png.string()) << "\n"
      << "set datafile separator ','\nset datafile columnheaders\n"
      << "set title " << quoted(title) << "\n"
      << "set grid\nset key top right\nset lmargin 10\n"
      << "set ylabel 'power (MW)'\nset xlabel 'time (min)'\nplot ";
    for (std::size_t i = 0; i < classes.size(); ++i) {
        s << (i == 0 ? quoted(csv.string()) : std::string("''")) << " using ($1/60):(column('vpp_"
          << vpp << "_" << classes[i] << "_p_mw')) with lines lw 1.5 lc rgb '" << kColours[i % 4]
          << "' title " << quoted(classes[i]) << (i + 1 < classes.size() ? ", " : "\n");
    }
    return run_gnuplot(s.str(), png, error);
}

}  // namespace packetgrid::report

namespace packetgrid::report {

bool write_paper_panels_figure(const std::filesystem::path& csv,
                               const PaperPanels& p,
                               const std::filesystem::path& png,
                               std::string* error) {
    const std::string f = quoted(csv.string());
    auto col = [](const std::string& name) { return "(column('" + name + "'))"; };
    std::ostringstream s;
    s << "set terminal pngcairo size 1400,1000 font 'Sans,10' noenhanced\n"
      << "set output " << quoted(png.string()) << "\n"
      << "set datafile separator ','\nset datafile columnheaders\n"
      << "set multiplot layout 2,2 title " << quoted(p.title) << "\n"
      << "set grid\nset key top right\nset xlabel 'time (min)'\n";
    // (a) PEM VPP power and reference.
    s << "set title '(a) PEM VPP " << p.pem << "'\nset ylabel 'regulation power (MW)'\n"
      << "plot " << f << " using ($1/60):" << col("vpp_" + p.pem + "_p_ref_mw")
      << " with lines lw 2 lc rgb '#d62728' title 'reference', '' using ($1/60):"
      << col("vpp_" + p.pem + "_p_mw") << " with lines lc rgb '#1f77b4' title 'power'\n";
    // (b) Battery power, reference and SoC.
    s << "set title '(b) battery " << p.battery << "'\nset ylabel 'power (MW)'\n"
      << "set y2label 'SoC'\nset y2range [0:1.05]\nset y2tics\n"
      << "plot " << f << " using ($1/60):" << col("vpp_" + p.battery + "_p_ref_mw")
      << " with lines lw 2 lc rgb '#d62728' title 'reference', '' using ($1/60):"
      << col("vpp_" + p.battery + "_p_mw") << " with lines lc rgb '#1f77b4' title 'power', "
      << "'' using ($1/60):" << col("vpp_" + p.battery + "_soc")
      << " axes x1y2 with lines lw 2 lc rgb '#2ca02c' title 'SoC'\n"
      << "unset y2label\nunset y2tics\nset autoscale y2\n";
    // (c) Generator outputs, as deviations from the schedule so that ext and g2 share an axis.
    s << "set title '(c) generator outputs'\nset ylabel 'P - P(0) (MW)'\nplot ";
    for (std::size_t i = 0; i < p.machines.size(); ++i) {
        const std::string c = "gen_" + p.machines[i] + "_p_mw";
        s << (i ? ", " : "") << f << " using ($1/60):(column('" << c << "') - " << p.initial_mw[i]
          << ") with lines lw 2 title '" << p.machines[i] << "'";
    }
    s << "\n";
    // (d) Generators' mean frequency.
    s << "set title '(d) generators'' mean frequency'\nset ylabel 'frequency (Hz)'\n"
      << "plot " << f << " using ($1/60):" << col("f_coi_hz")
      << " with lines lw 1 lc rgb '#9467bd' title 'centre of inertia'\n"
      << "unset multiplot\n";
    return run_gnuplot(s.str(), png, error);
}

bool write_comparison_figure(const std::vector<ComparedRun>& runs,
                             const ComparisonPanels& p,
                             const std::filesystem::path& png,
                             std::string* error) {
    // One colour per run, shared by every panel; a dashed line of the same colour is the
    // run's reference where a panel has one.
    static const char* const kColours[] = {"#d62728", "#1f77b4", "#2ca02c", "#9467bd"};
    auto colour = [&](std::size_t i) { return kColours[i % std::size(kColours)]; };
    std::ostringstream s;
    s << "set terminal pngcairo size 1400,1200 font 'Sans,10' noenhanced\n"
      << "set output " << quoted(png.string()) << "\n"
      << "set datafile separator ','\nset datafile columnheaders\n"
      << "set multiplot layout 3,2 title " << quoted(p.title) << "\n"
      << "set grid\nset key top right\nset xlabel 'time (min)'\n";
    auto panel = [&](const std::string& title, const std::string& ylabel, const std::string& column,
                     const std::string& reference) {
        s << "set title " << quoted(title) << "\nset ylabel " << quoted(ylabel) << "\nplot ";
        for (std::size_t i = 0; i < runs.size(); ++i) {
            const std::string f = quoted(runs[i].csv.string());
            s << (i ? ", " : "") << f << " using ($1/60):(column('" << column << "'))"
              << " with lines lw 2 lc rgb '" << colour(i) << "' title " << quoted(runs[i].label);
            if (!reference.empty())
                s << ", " << f << " using ($1/60):(column('" << reference << "'))"
                  << " with lines lw 1 dt 2 lc rgb '" << colour(i) << "' title "
                  << quoted(runs[i].label + " reference");
        }
        s << "\n";
    };
    const std::string b = "vpp_" + p.battery + "_", v = "vpp_" + p.pem + "_";
    panel("battery VPP '" + p.battery + "': power", "power (MW)", b + "p_mw", b + "p_ref_mw");
    s << "set yrange [0:1.05]\nset key bottom right\n";
    panel("battery VPP '" + p.battery + "': state of charge", "SoC", b + "soc", "");
    s << "set autoscale y\nset key top right\n";
    panel("PEM VPP '" + p.pem + "': regulation power", "power (MW)", v + "p_mw", v + "p_ref_mw");
    s << "set key bottom right\n";
    panel("PEM VPP '" + p.pem + "': state of charge", "SoC", v + "soc", "");
    s << "set key top right\n";
    panel("machine '" + p.machine + "': output", "P (MW)", "gen_" + p.machine + "_p_mw", "");
    panel("generators' mean frequency", "frequency (Hz)", "f_coi_hz", "");
    s << "unset multiplot\n";
    return run_gnuplot(s.str(), png, error);
}

}  // namespace packetgrid::report
