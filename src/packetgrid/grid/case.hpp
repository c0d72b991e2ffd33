// SPDX-License-Identifier: MIT
#pragma once

// A transmission case in MATPOWER's data model (MATPOWER User's Manual, "caseformat"):
// powers in MW / MVAr, per-unit impedances on the system base, angles in degrees. Rows keep
// the file's order, and each row remembers the line it came from for messages.
//
// Sign convention: generator power is generation-positive, load (Pd, and Gs at 1 pu voltage)
// consumption-positive.

#include <filesystem>
#include <string>
#include <unordered_map>
#include <vector>

namespace packetgrid::grid {

enum class BusType { kPq = 1, kPv = 2, kRef = 3, kIsolated = 4 };

struct Bus {
    int number = 0;
    BusType type = BusType::kPq;
    double pd_mw = 0.0, qd_mvar = 0.0;
    double gs_mw = 0.0, bs_mvar = 0.0;  ///< shunt at 1 pu voltage
    int area = 1;
    double vm_pu = 1.0, va_deg = 0.0;
    double base_kv = 0.0;
    int zone = 1;
    double vmax_pu = 1.1, vmin_pu = 0.9;
    int line = 0;  ///< line of the row in its file
};

struct Generator {
    int bus = 0;
    double pg_mw = 0.0, qg_mvar = 0.0;
    double qmax_mvar = 0.0, qmin_mvar = 0.0;
    double vg_pu = 1.0;
    double mbase_mva = 100.0;
    bool in_service = true;
    double pmax_mw = 0.0, pmin_mw = 0.0;
    double ramp_agc_mw_per_min = 0.0;  ///< MATPOWER column 17 (RAMP_AGC); 0 when absent
    /// From the optional cell arrays mpc.gen_name and mpc.genfuel ("" when absent).
    std::string name;
    std::string fuel;
    /// PSS/E machine id (RAW generator record, without quotes or spaces): with the bus it
    /// names the machine in a DYR file. A MATPOWER case numbers a bus's generators "1", "2", ...
    std::string id = "1";
    /// PSS/E ZSORCE, per unit on mBase: the machine's source impedance (its subtransient, or
    /// for GENCLS its transient, reactance). 0 when the case does not give it (MATPOWER).
    double zsource_r_pu = 0.0, zsource_x_pu = 0.0;
    int line = 0;

    /// Wind and solar units are injections without inertia or droop in the dynamics.
    bool is_renewable() const;
};

struct Branch {
    int f_bus = 0, t_bus = 0;
    double r_pu = 0.0, x_pu = 0.0, b_pu = 0.0;
    double rate_a_mva = 0.0, rate_b_mva = 0.0, rate_c_mva = 0.0;  ///< 0 = unlimited
    double tap = 0.0;  ///< off-nominal ratio at the from end; 0 means 1
    double shift_deg = 0.0;
    bool in_service = true;
    /// PSS/E circuit id (without quotes or spaces); "1" for a MATPOWER case.
    std::string circuit = "1";
    int line = 0;

    double tap_or_one() const { return tap == 0.0 ? 1.0 : tap; }
};

/// One gencost row: model 1 is piecewise linear (x1, y1, ..., xn, yn, MW and $/h); model 2 is
/// polynomial, coefficients highest order first ($/h per MW^k).
struct GenCost {
    int model = 2;
    double startup = 0.0, shutdown = 0.0;
    std::vector<double> coefficients;
    int line = 0;
};

struct Case {
    std::string name;              ///< file stem
    std::filesystem::path source;  ///< for messages
    double base_mva = 100.0;
    std::vector<Bus> buses;
    std::vector<Generator> generators;
    std::vector<Branch> branches;
    std::vector<GenCost> gencost;  ///< empty, one row per generator, or two (P then Q)

    /// Row index of a bus number; -1 when absent.
    int bus_index(int number) const;
    /// Rebuilds the bus-number index (after editing `buses`).
    void reindex();

    /// "file:line" of a row, for messages.
    std::string where(int line) const;

  private:
    std::unordered_map<int, int> index_;
};

/// Checks what every solver relies on: a positive base, unique bus numbers, known bus types,
/// every generator and branch at an existing bus, gencost rows matching the generators.
/// Throws core::ConfigError naming file, line and row.
void validate(const Case& c);

}  // namespace packetgrid::grid
