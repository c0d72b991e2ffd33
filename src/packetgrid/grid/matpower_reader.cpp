// SPDX-License-Identifier: MIT
#include "packetgrid/grid/matpower_reader.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::grid {

namespace {

struct Matrix {
    std::vector<std::vector<double>> rows;
    std::vector<int> lines;
    int line = 0;
};

struct Cell {
    std::vector<std::string> items;
    int line = 0;
};

struct Fields {
    std::map<std::string, Matrix> matrices;
    std::map<std::string, Cell> cells;
    std::map<std::string, double> scalars;
    std::map<std::string, std::string> strings;
};

// A small scanner for the subset of MATLAB that case files use.
class Scanner {
  public:
    Scanner(const std::string& text, std::string file) : s_(text), file_(std::move(file)) {}

    Fields parse() {
        Fields f;
        for (;;) {
            skip_blank(true);
            if (eof()) break;
            const int line = line_;
            std::string name = identifier();
            if (name.empty()) fail(line, fmt::format("unexpected '{}'", peek_text()));
            if (name == "function") {
                skip_line();
                continue;
            }
            if (name == "end" || name == "return") {
                skip_statement_end();
                continue;
            }
            if (name.rfind("mpc.", 0) == 0) name = name.substr(4);
            skip_blank(false);
            if (!consume('=')) fail(line, fmt::format("expected '=' after '{}'", name));
            skip_blank(false);
            if (consume('[')) {
                Matrix m = matrix(line);
                f.matrices[name] = std::move(m);
            } else if (consume('{')) {
                f.cells[name] = cell(line);
            } else if (peek() == '\'') {
                f.strings[name] = quoted();
            } else {
                f.scalars[name] = number(line);
            }
            skip_statement_end();
        }
        return f;
    }

  private:
    bool eof() const { return i_ >= s_.size(); }
    char peek() const { return eof() ? '\0' : s_[i_]; }
    std::string peek_text() const {
        return s_.substr(i_, std::min<std::size_t>(12, s_.size() - i_));
    }
    bool consume(char c) {
        if (peek() != c) return false;
        ++i_;
        return true;
    }
    [[noreturn]] void fail(int line, const std::string& what) const {
        throw core::ConfigError(fmt::format("{}:{}: syntax error: {}", file_, line, what));
    }
    void skip_comment() {
        while (!eof() && s_[i_] != '\n') ++i_;
    }
    // Skips spaces, tabs, comments, `...` continuations and (if `newlines`) line breaks.
    void skip_blank(bool newlines) {
        while (!eof()) {
            const char c = s_[i_];
            if (c == ' ' || c == '\t' || c == '\r') {
                ++i_;
            } else if (c == '%') {
                skip_comment();
            } else if (s_.compare(i_, 3, "...") == 0) {
                skip_comment();
                if (!eof()) ++i_, ++line_;
            } else if (c == '\n' && newlines) {
                ++i_, ++line_;
            } else {
                return;
            }
        }
    }
    void skip_line() {
        skip_comment();
        if (!eof()) ++i_, ++line_;
    }
    void skip_statement_end() {
        skip_blank(false);
        while (consume(';') || consume(',')) skip_blank(false);
        if (eof()) return;
        if (peek() != '\n')
            fail(line_, fmt::format("expected the end of the statement, found '{}'", peek_text()));
    }
    std::string identifier() {
        const std::size_t start = i_;
        while (!eof() &&
               (std::isalnum(static_cast<unsigned char>(s_[i_])) || s_[i_] == '_' || s_[i_] == '.'))
            ++i_;
        return s_.substr(start, i_ - start);
    }
    std::string quoted() {
        const int line = line_;
        ++i_;
        std::string out;
        for (;;) {
            if (eof() || peek() == '\n') fail(line, "unterminated string");
            const char c = s_[i_++];
            if (c == '\'') {
                if (peek() != '\'') break;
                ++i_;
            }
            out.push_back(c);
        }
        return out;
    }
    double number(int line) {
        const char* begin = s_.c_str() + i_;
        char* end = nullptr;
        const double v = std::strtod(begin, &end);
        if (end == begin) fail(line, fmt::format("expected a number, found '{}'", peek_text()));
        i_ += static_cast<std::size_t>(end - begin);
        const char next = peek();
        if (std::isalpha(static_cast<unsigned char>(next)) || next == '_')
            fail(line, "malformed number");
        return v;
    }
    Matrix matrix(int line) {
        Matrix m;
        m.line = line;
        std::vector<double> row;
        int row_line = line_;
        auto end_row = [&] {
            if (!row.empty()) {
                if (!m.rows.empty() && row.size() != m.rows.front().size())
                    fail(row_line,
                         fmt::format("matrix row {} has {} values, row 1 has {}", m.rows.size() + 1,
                                     row.size(), m.rows.front().size()));
                m.rows.push_back(std::move(row));
                m.lines.push_back(row_line);
            }
            row.clear();
        };
        for (;;) {
            skip_blank(false);
            if (eof()) fail(line, "matrix is not closed with ']'");
            const char c = peek();
            if (c == ']') {
                ++i_;
                end_row();
                return m;
            }
            if (c == ';' || c == '\n') {
                ++i_;
                end_row();
                if (c == '\n') ++line_;
                row_line = line_;
                continue;
            }
            if (c == ',') {
                ++i_;
                continue;
            }
            if (row.empty()) row_line = line_;
            row.push_back(number(line_));
        }
    }
    Cell cell(int line) {
        Cell cl;
        cl.line = line;
        for (;;) {
            skip_blank(true);
            if (eof()) fail(line, "cell array is not closed with '}'");
            const char c = peek();
            if (c == '}') {
                ++i_;
                return cl;
            }
            if (c == ';' || c == ',') {
                ++i_;
                continue;
            }
            if (c != '\'')
                fail(line_, fmt::format("expected a quoted string, found '{}'", peek_text()));
            cl.items.push_back(quoted());
        }
    }

    const std::string& s_;
    std::string file_;
    std::size_t i_ = 0;
    int line_ = 1;
};

class RowReader {
  public:
    RowReader(const Case& c, const char* table, const Matrix& m, std::size_t min_cols)
        : c_(c), table_(table), m_(m) {
        if (!m.rows.empty() && m.rows.front().size() < min_cols)
            throw core::ConfigError(fmt::format("{}: mpc.{} has {} columns, needs at least {}",
                                                c.where(m.line), table, m.rows.front().size(),
                                                min_cols));
    }
    double real(std::size_t row, std::size_t col, bool finite = true) const {
        const double v = col < m_.rows[row].size() ? m_.rows[row][col] : 0.0;
        if (finite && !std::isfinite(v)) fail(row, col, "is not finite");
        return v;
    }
    int integer(std::size_t row, std::size_t col) const {
        const double v = real(row, col);
        if (v != std::round(v) || std::abs(v) > 2e9) fail(row, col, "is not an integer");
        return static_cast<int>(v);
    }
    int line(std::size_t row) const { return m_.lines[row]; }

  private:
    [[noreturn]] void fail(std::size_t row, std::size_t col, const char* what) const {
        throw core::ConfigError(fmt::format("{}: mpc.{} row {} column {} ({}) {}",
                                            c_.where(m_.lines[row]), table_, row + 1, col + 1,
                                            m_.rows[row][col], what));
    }
    const Case& c_;
    const char* table_;
    const Matrix& m_;
};

const Matrix& required(const Fields& f, const Case& c, const char* name) {
    const auto it = f.matrices.find(name);
    if (it == f.matrices.end())
        throw core::ConfigError(fmt::format("{}: no mpc.{} matrix", c.source.string(), name));
    return it->second;
}

void read_names(const Fields& f,
                const Case& c,
                const char* name,
                std::size_t n,
                std::vector<std::string>* out) {
    const auto it = f.cells.find(name);
    if (it == f.cells.end()) return;
    if (it->second.items.size() != n)
        throw core::ConfigError(fmt::format("{}: mpc.{} has {} entries for {} generators",
                                            c.where(it->second.line), name, it->second.items.size(),
                                            n));
    *out = it->second.items;
}

Case build(const Fields& f, const std::filesystem::path& name) {
    Case c;
    c.source = name;
    c.name = name.stem().string();
    if (const auto it = f.scalars.find("baseMVA"); it != f.scalars.end())
        c.base_mva = it->second;
    else
        throw core::ConfigError(name.string() + ": no baseMVA");

    const Matrix& bus = required(f, c, "bus");
    RowReader b(c, "bus", bus, 13);
    for (std::size_t i = 0; i < bus.rows.size(); ++i) {
        Bus x;
        x.number = b.integer(i, 0);
        x.type = static_cast<BusType>(b.integer(i, 1));
        x.pd_mw = b.real(i, 2);
        x.qd_mvar = b.real(i, 3);
        x.gs_mw = b.real(i, 4);
        x.bs_mvar = b.real(i, 5);
        x.area = b.integer(i, 6);
        x.vm_pu = b.real(i, 7);
        x.va_deg = b.real(i, 8);
        x.base_kv = b.real(i, 9);
        x.zone = b.integer(i, 10);
        x.vmax_pu = b.real(i, 11);
        x.vmin_pu = b.real(i, 12);
        x.line = b.line(i);
        c.buses.push_back(x);
    }
    c.reindex();

    const Matrix& gen = required(f, c, "gen");
    RowReader g(c, "gen", gen, 10);
    for (std::size_t i = 0; i < gen.rows.size(); ++i) {
        Generator x;
        x.bus = g.integer(i, 0);
        x.pg_mw = g.real(i, 1);
        x.qg_mvar = g.real(i, 2);
        x.qmax_mvar = g.real(i, 3, false);
        x.qmin_mvar = g.real(i, 4, false);
        x.vg_pu = g.real(i, 5);
        x.mbase_mva = g.real(i, 6);
        x.in_service = g.real(i, 7) > 0.0;
        x.pmax_mw = g.real(i, 8, false);
        x.pmin_mw = g.real(i, 9, false);
        if (gen.rows[i].size() > 16) x.ramp_agc_mw_per_min = g.real(i, 16, false);
        x.line = g.line(i);
        c.generators.push_back(x);
    }
    std::vector<std::string> names, fuels;
    read_names(f, c, "gen_name", c.generators.size(), &names);
    read_names(f, c, "genfuel", c.generators.size(), &fuels);
    for (std::size_t i = 0; i < c.generators.size(); ++i) {
        c.generators[i].name = names.empty() ? fmt::format("gen{}", i + 1) : names[i];
        if (!fuels.empty()) c.generators[i].fuel = fuels[i];
    }
    // PSS/E-style names, so a DYR file can refer to a MATPOWER case's machines and branches:
    // a bus's machines "1", "2", ... and the parallel circuits of a bus pair the same way.
    std::map<int, int> machines_at_bus;
    for (Generator& x : c.generators) x.id = std::to_string(++machines_at_bus[x.bus]);

    const Matrix& branch = required(f, c, "branch");
    RowReader r(c, "branch", branch, 11);
    for (std::size_t i = 0; i < branch.rows.size(); ++i) {
        Branch x;
        x.f_bus = r.integer(i, 0);
        x.t_bus = r.integer(i, 1);
        x.r_pu = r.real(i, 2);
        x.x_pu = r.real(i, 3);
        x.b_pu = r.real(i, 4);
        x.rate_a_mva = r.real(i, 5, false);
        x.rate_b_mva = r.real(i, 6, false);
        x.rate_c_mva = r.real(i, 7, false);
        x.tap = r.real(i, 8);
        x.shift_deg = r.real(i, 9);
        x.in_service = r.real(i, 10) > 0.0;
        x.line = r.line(i);
        c.branches.push_back(x);
    }
    std::map<std::pair<int, int>, int> circuits;
    for (Branch& x : c.branches)
        x.circuit =
            std::to_string(++circuits[{std::min(x.f_bus, x.t_bus), std::max(x.f_bus, x.t_bus)}]);

    if (const auto it = f.matrices.find("gencost"); it != f.matrices.end()) {
        const Matrix& gc = it->second;
        RowReader k(c, "gencost", gc, 4);
        for (std::size_t i = 0; i < gc.rows.size(); ++i) {
            GenCost x;
            x.model = k.integer(i, 0);
            x.startup = k.real(i, 1);
            x.shutdown = k.real(i, 2);
            // In 64 bits: a row's n may be any integer the file holds (2 * n overflowed int).
            const std::int64_t n = k.integer(i, 3);
            const std::int64_t count = x.model == 1 ? 2 * n : n;
            if (n < 0 || count > static_cast<std::int64_t>(gc.rows[i].size()) - 4)
                throw core::ConfigError(
                    fmt::format("{}: mpc.gencost row {}: n = {} needs {} values, the row has {}",
                                c.where(k.line(i)), i + 1, n, count, gc.rows[i].size() - 4));
            for (std::size_t j = 0; j < static_cast<std::size_t>(count); ++j)
                x.coefficients.push_back(k.real(i, 4 + j));
            x.line = k.line(i);
            c.gencost.push_back(std::move(x));
        }
    }
    validate(c);
    return c;
}

// Shortest decimal text that reads back to the same double.
std::string num(double v) {
    if (std::isinf(v)) return v > 0 ? "Inf" : "-Inf";
    return fmt::format("{}", v);
}

}  // namespace

Case parse_matpower(const std::string& text, const std::filesystem::path& name) {
    Scanner scanner(text, name.string());
    return build(scanner.parse(), name);
}

Case read_matpower(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) throw core::IoError(file.string() + ": cannot read the case file");
    std::ostringstream os;
    os << in.rdbuf();
    return parse_matpower(os.str(), file);
}

std::string to_matpower(const Case& c,
                        const std::string& function_name,
                        const std::string& header) {
    std::string out = fmt::format("function mpc = {}\n", function_name);
    std::istringstream lines(header);
    for (std::string l; std::getline(lines, l);)
        out += l.empty() ? std::string("%\n") : fmt::format("%   {}\n", l);
    out += "\n%% MATPOWER Case Format : Version 2\nmpc.version = '2';\n\n";
    out += fmt::format("%% system MVA base\nmpc.baseMVA = {};\n\n", num(c.base_mva));
    out += "%% bus data\n%\tbus_i\ttype\tPd\tQd\tGs\tBs\tarea\tVm\tVa\tbaseKV\tzone\tVmax\tVmin\n";
    out += "mpc.bus = [\n";
    for (const Bus& b : c.buses)
        out += fmt::format("\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{};\n", b.number,
                           static_cast<int>(b.type), num(b.pd_mw), num(b.qd_mvar), num(b.gs_mw),
                           num(b.bs_mvar), b.area, num(b.vm_pu), num(b.va_deg), num(b.base_kv),
                           b.zone, num(b.vmax_pu), num(b.vmin_pu));
    out +=
        "];\n\n%% generator data\n%\tbus\tPg\tQg\tQmax\tQmin\tVg\tmBase\tstatus\tPmax\tPmin"
        "\tPc1\tPc2\tQc1min\tQc1max\tQc2min\tQc2max\tramp_agc\tramp_10\tramp_30\tramp_q\tapf\n";
    out += "mpc.gen = [\n";
    for (const Generator& g : c.generators)
        out += fmt::format(
            "\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t0\t0\t0\t0\t0\t0\t{}\t0\t0\t0\t0;\n", g.bus,
            num(g.pg_mw), num(g.qg_mvar), num(g.qmax_mvar), num(g.qmin_mvar), num(g.vg_pu),
            num(g.mbase_mva), g.in_service ? 1 : 0, num(g.pmax_mw), num(g.pmin_mw),
            num(g.ramp_agc_mw_per_min));
    out +=
        "];\n\n%% branch data\n%\tfbus\ttbus\tr\tx\tb\trateA\trateB\trateC\tratio\tangle"
        "\tstatus\tangmin\tangmax\n";
    out += "mpc.branch = [\n";
    for (const Branch& br : c.branches)
        out += fmt::format("\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t-360\t360;\n", br.f_bus,
                           br.t_bus, num(br.r_pu), num(br.x_pu), num(br.b_pu), num(br.rate_a_mva),
                           num(br.rate_b_mva), num(br.rate_c_mva), num(br.tap), num(br.shift_deg),
                           br.in_service ? 1 : 0);
    out += "];\n";
    if (!c.gencost.empty()) {
        out +=
            "\n%%-----  OPF Data  -----%%\n%% generator cost data\n"
            "%\t2\tstartup\tshutdown\tn\tc(n-1)\t...\tc0\nmpc.gencost = [\n";
        std::size_t width = 0;
        for (const GenCost& k : c.gencost) width = std::max(width, k.coefficients.size());
        for (const GenCost& k : c.gencost) {
            out += fmt::format("\t{}\t{}\t{}\t{}", k.model, num(k.startup), num(k.shutdown),
                               k.model == 1 ? k.coefficients.size() / 2 : k.coefficients.size());
            for (std::size_t j = 0; j < width; ++j)
                out +=
                    fmt::format("\t{}", num(j < k.coefficients.size() ? k.coefficients[j] : 0.0));
            out += ";\n";
        }
        out += "];\n";
    }
    auto cell = [&](const char* name, auto get) {
        out += fmt::format("\nmpc.{} = {{\n", name);
        for (const Generator& g : c.generators) out += fmt::format("\t'{}';\n", get(g));
        out += "};\n";
    };
    cell("gen_name", [](const Generator& g) { return g.name; });
    cell("genfuel", [](const Generator& g) { return g.fuel; });
    return out;
}

}  // namespace packetgrid::grid
