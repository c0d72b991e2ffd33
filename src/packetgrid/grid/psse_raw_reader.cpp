// SPDX-License-Identifier: MIT
#include "packetgrid/grid/psse_raw_reader.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <sstream>

#include "packetgrid/core/errors.hpp"
#include "packetgrid/grid/matpower_reader.hpp"

namespace packetgrid::grid {

namespace {

// One data record of a RAW file: its fields (quotes removed) and the line it came from.
struct Record {
    std::vector<std::string> fields;
    int line = 0;
};

// Splits a RAW line: fields separated by commas or blanks, strings in single quotes, a '/'
// outside quotes ends the data. Two commas in a row leave an empty (defaulted) field.
std::vector<std::string> split_fields(const std::string& s) {
    std::vector<std::string> out;
    std::string cur;
    bool have = false, after_comma = true;
    std::size_t i = 0;
    auto finish = [&] {
        if (have || after_comma) out.push_back(cur);
        cur.clear();
        have = false;
    };
    while (i < s.size()) {
        const char ch = s[i];
        if (ch == '\'' || ch == '"') {
            const std::size_t end = s.find(ch, i + 1);
            cur = s.substr(i + 1, end == std::string::npos ? std::string::npos : end - i - 1);
            have = true;
            i = end == std::string::npos ? s.size() : end + 1;
            continue;
        }
        if (ch == '/') break;
        if (ch == ',') {
            finish();
            after_comma = true;
        } else if (ch == ' ' || ch == '\t' || ch == '\r') {
            if (have) {
                finish();
                after_comma = false;
            }
        } else {
            cur.push_back(ch);
            have = true;
            after_comma = false;
        }
        ++i;
    }
    if (have) finish();
    return out;
}

std::string trimmed(std::string s) {
    const auto b = s.find_first_not_of(" \t");
    const auto e = s.find_last_not_of(" \t");
    return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

class RawParser {
  public:
    RawParser(const std::string& text, std::filesystem::path name) : name_(std::move(name)) {
        std::istringstream in(text);
        std::string l;
        while (std::getline(in, l)) lines_.push_back(l);
        out_.c.name = name_.stem().string();
        out_.c.source = name_;
    }

    PsseCase parse() {
        header();
        buses();
        loads();
        fixed_shunts();
        generators();
        branches();
        transformers();
        rest();
        out_.c.reindex();
        validate(out_.c);
        return std::move(out_);
    }

  private:
    [[noreturn]] void fail(int line, const std::string& what) const {
        throw core::ConfigError(fmt::format("{}:{}: {}", name_.string(), line, what));
    }
    void warn(int line, const std::string& what) {
        out_.warnings.push_back(fmt::format("{}:{}: {}", name_.string(), line, what));
    }

    // The next record of the current section, or none at its "0 /" terminator (or at "Q").
    std::optional<Record> next(const char* section) {
        while (pos_ < lines_.size()) {
            const std::string& l = lines_[pos_++];
            const std::string t = trimmed(l);
            if (t.empty() || t.rfind("@!", 0) == 0) continue;
            if (t == "Q" || t.rfind("Q ", 0) == 0) {
                ended_ = true;
                return std::nullopt;
            }
            Record r{split_fields(l), static_cast<int>(pos_)};
            if (r.fields.empty()) continue;
            if (r.fields.size() == 1 && trimmed(r.fields[0]) == "0") return std::nullopt;
            current_ = section;
            return r;
        }
        ended_ = true;
        return std::nullopt;
    }
    Record continuation(const Record& first, const char* what) {
        while (pos_ < lines_.size()) {
            const std::string& l = lines_[pos_++];
            if (trimmed(l).empty()) continue;
            return Record{split_fields(l), static_cast<int>(pos_)};
        }
        fail(first.line, fmt::format("{} record ends before its {}", current_, what));
    }

    std::string text(const Record& r,
                     std::size_t k,
                     const char* field,
                     const char* fallback = nullptr) const {
        if (k < r.fields.size() && !trimmed(r.fields[k]).empty()) {
            std::string v = trimmed(r.fields[k]);
            v.erase(std::remove(v.begin(), v.end(), ' '), v.end());
            return v;
        }
        if (fallback) return fallback;
        fail(r.line, fmt::format("{} record: field {} ({}) is missing", current_, k + 1, field));
    }
    double real(const Record& r,
                std::size_t k,
                const char* field,
                std::optional<double> fallback = std::nullopt) const {
        if (k >= r.fields.size() || trimmed(r.fields[k]).empty()) {
            if (fallback) return *fallback;
            fail(r.line,
                 fmt::format("{} record: field {} ({}) is missing", current_, k + 1, field));
        }
        const std::string s = trimmed(r.fields[k]);
        char* end = nullptr;
        errno = 0;
        const double v = std::strtod(s.c_str(), &end);
        if (end == s.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(v))
            fail(r.line, fmt::format("{} record: field {} ({}) = '{}' is not a number", current_,
                                     k + 1, field, s));
        return v;
    }
    int integer(const Record& r,
                std::size_t k,
                const char* field,
                std::optional<int> fallback = std::nullopt) const {
        const double v =
            real(r, k, field, fallback ? std::optional<double>(*fallback) : std::nullopt);
        if (v != std::floor(v) || std::abs(v) > 2e9)
            fail(r.line, fmt::format("{} record: field {} ({}) = {} is not an integer", current_,
                                     k + 1, field, v));
        return static_cast<int>(v);
    }
    Bus& bus_at(const Record& r, int number, const char* field) {
        const int k = out_.c.bus_index(number);
        if (k < 0)
            fail(r.line, fmt::format("{} record: {} = {} is not a bus of the case", current_, field,
                                     number));
        return out_.c.buses[static_cast<std::size_t>(k)];
    }

    void header() {
        std::size_t k = 0;
        while (k < lines_.size() && trimmed(lines_[k]).rfind("@!", 0) == 0) ++k;
        if (k >= lines_.size()) fail(1, "empty file: no RAW header");
        current_ = "header";
        const Record h{split_fields(lines_[k]), static_cast<int>(k + 1)};
        if (integer(h, 0, "IC", 0) != 0)
            fail(h.line,
                 "header: IC = 1 (a change case) is not a base case; only base cases are read");
        out_.c.base_mva = real(h, 1, "SBASE", 100.0);
        version_ = integer(h, 2, "REV", 33);
        if (version_ != 32 && version_ != 33)
            fail(h.line,
                 fmt::format("header: REV = {} is not read; versions 32 and 33 are", version_));
        out_.base_frequency_hz = real(h, 5, "BASFRQ", 60.0);
        pos_ = k + 3;  // the header and its two title lines
    }

    void buses() {
        while (auto r = next("bus")) {
            Bus b;
            b.number = integer(*r, 0, "I");
            b.base_kv = real(*r, 2, "BASKV", 0.0);
            const int ide = integer(*r, 3, "IDE", 1);
            if (ide < 1 || ide > 4)
                fail(r->line, fmt::format("bus record: IDE = {} is not 1-4", ide));
            b.type = static_cast<BusType>(ide);
            b.area = integer(*r, 4, "AREA", 1);
            b.zone = integer(*r, 5, "ZONE", 1);
            b.vm_pu = real(*r, 7, "VM", 1.0);
            b.va_deg = real(*r, 8, "VA", 0.0);
            if (version_ == 33) {
                b.vmax_pu = real(*r, 9, "NVHI", 1.1);
                b.vmin_pu = real(*r, 10, "NVLO", 0.9);
            }
            b.line = r->line;
            out_.c.buses.push_back(b);
        }
        out_.c.reindex();
    }

    void loads() {
        while (auto r = next("load")) {
            Bus& b = bus_at(*r, integer(*r, 0, "I"), "I");
            if (integer(*r, 2, "STATUS", 1) == 0) continue;
            const double ip = real(*r, 7, "IP", 0.0), iq = real(*r, 8, "IQ", 0.0);
            b.pd_mw += real(*r, 5, "PL", 0.0) + ip;
            b.qd_mvar += real(*r, 6, "QL", 0.0) + iq;
            b.gs_mw += real(*r, 9, "YP", 0.0);
            b.bs_mvar += real(*r, 10, "YQ", 0.0);
            if (ip != 0.0 || iq != 0.0)
                warn(r->line, fmt::format("load at bus {}: its constant-current part (IP, IQ) is "
                                          "taken as constant power in the power flow",
                                          b.number));
        }
    }

    void fixed_shunts() {
        while (auto r = next("fixed shunt")) {
            Bus& b = bus_at(*r, integer(*r, 0, "I"), "I");
            if (integer(*r, 2, "STATUS", 1) == 0) continue;
            b.gs_mw += real(*r, 3, "GL", 0.0);
            b.bs_mvar += real(*r, 4, "BL", 0.0);
        }
    }

    void generators() {
        while (auto r = next("generator")) {
            Generator g;
            g.bus = integer(*r, 0, "I");
            bus_at(*r, g.bus, "I");
            g.id = text(*r, 1, "ID", "1");
            g.pg_mw = real(*r, 2, "PG", 0.0);
            g.qg_mvar = real(*r, 3, "QG", 0.0);
            g.qmax_mvar = real(*r, 4, "QT", 9999.0);
            g.qmin_mvar = real(*r, 5, "QB", -9999.0);
            g.vg_pu = real(*r, 6, "VS", 1.0);
            const int ireg = integer(*r, 7, "IREG", 0);
            g.mbase_mva = real(*r, 8, "MBASE", out_.c.base_mva);
            g.zsource_r_pu = real(*r, 9, "ZR", 0.0);
            g.zsource_x_pu = real(*r, 10, "ZX", 1.0);
            if (real(*r, 11, "RT", 0.0) != 0.0 || real(*r, 12, "XT", 0.0) != 0.0)
                fail(r->line, fmt::format("generator {} '{}': a step-up transformer in the "
                                          "generator record (RT, XT) is not modelled; enter it "
                                          "as a transformer",
                                          g.bus, g.id));
            g.in_service = integer(*r, 14, "STAT", 1) != 0;
            g.pmax_mw = real(*r, 16, "PT", 9999.0);
            g.pmin_mw = real(*r, 17, "PB", -9999.0);
            g.name = fmt::format("{}_{}", g.bus, g.id);
            if (ireg != 0 && ireg != g.bus)
                warn(r->line, fmt::format("generator {} '{}' regulates bus {}; the power flow "
                                          "holds its own terminal at VS instead",
                                          g.bus, g.id, ireg));
            g.line = r->line;
            out_.c.generators.push_back(g);
        }
    }

    void branches() {
        while (auto r = next("branch")) {
            Branch br;
            br.f_bus = std::abs(integer(*r, 0, "I"));
            br.t_bus = std::abs(integer(*r, 1, "J"));
            br.circuit = text(*r, 2, "CKT", "1");
            br.r_pu = real(*r, 3, "R", 0.0);
            br.x_pu = real(*r, 4, "X");
            br.b_pu = real(*r, 5, "B", 0.0);
            br.rate_a_mva = real(*r, 6, "RATEA", 0.0);
            br.rate_b_mva = real(*r, 7, "RATEB", 0.0);
            br.rate_c_mva = real(*r, 8, "RATEC", 0.0);
            br.in_service = integer(*r, 13, "ST", 1) != 0;
            br.line = r->line;
            // Line shunts (GI + jBI at the I end, GJ + jBJ at the J end) as bus shunts: the
            // same admittance while the line is in, and kept when it trips.
            const double gi = real(*r, 9, "GI", 0.0), bi = real(*r, 10, "BI", 0.0);
            const double gj = real(*r, 11, "GJ", 0.0), bj = real(*r, 12, "BJ", 0.0);
            if (br.in_service && (gi != 0.0 || bi != 0.0 || gj != 0.0 || bj != 0.0)) {
                Bus& f = bus_at(*r, br.f_bus, "I");
                f.gs_mw += gi * out_.c.base_mva;
                f.bs_mvar += bi * out_.c.base_mva;
                Bus& t = bus_at(*r, br.t_bus, "J");
                t.gs_mw += gj * out_.c.base_mva;
                t.bs_mvar += bj * out_.c.base_mva;
            }
            out_.c.branches.push_back(br);
        }
    }

    // A winding's off-nominal ratio in per unit of its bus's base voltage (CW codes 1-3).
    double winding_ratio(const Record& r, int cw, double windv, double nomv, int bus) {
        if (cw == 1) return windv;
        const double kv = bus_at(r, bus, "I or J").base_kv;
        if (!(kv > 0.0))
            fail(r.line, fmt::format("transformer record: CW = {} needs the base voltage of bus {}",
                                     cw, bus));
        if (cw == 2) return windv / kv;
        if (cw == 3) return windv * (nomv == 0.0 ? kv : nomv) / kv;
        fail(r.line, fmt::format("transformer record: CW = {} is not 1, 2 or 3", cw));
    }

    void transformers() {
        while (auto r1 = next("transformer")) {
            const int i = std::abs(integer(*r1, 0, "I")), j = std::abs(integer(*r1, 1, "J"));
            if (integer(*r1, 2, "K", 0) != 0)
                fail(r1->line, fmt::format("transformer {}-{}-{}: three-winding transformers are "
                                           "not modelled",
                                           i, j, integer(*r1, 2, "K", 0)));
            const Record r2 = continuation(*r1, "second line (R1-2, X1-2, SBASE1-2)");
            const Record r3 = continuation(*r1, "third line (WINDV1, NOMV1, ANG1, ...)");
            const Record r4 = continuation(*r1, "fourth line (WINDV2, NOMV2)");
            Branch br;
            br.f_bus = i;
            br.t_bus = j;
            br.circuit = text(*r1, 3, "CKT", "1");
            const int cw = integer(*r1, 4, "CW", 1), cz = integer(*r1, 5, "CZ", 1),
                      cm = integer(*r1, 6, "CM", 1);
            br.in_service = integer(*r1, 11, "STAT", 1) != 0;
            br.line = r1->line;
            double r = real(r2, 0, "R1-2", 0.0), x = real(r2, 1, "X1-2");
            const double sbase = real(r2, 2, "SBASE1-2", out_.c.base_mva);
            if (cz == 3) {  // R is the load loss in W, X the impedance magnitude (pu)
                r = r / 1e6 / sbase;
                x = std::sqrt(std::max(0.0, x * x - r * r));
            }
            if (cz == 2 || cz == 3) {
                r *= out_.c.base_mva / sbase;
                x *= out_.c.base_mva / sbase;
            } else if (cz != 1) {
                fail(r2.line, fmt::format("transformer {}-{}: CZ = {} is not 1, 2 or 3", i, j, cz));
            }
            const double t1 =
                winding_ratio(r3, cw, real(r3, 0, "WINDV1", 1.0), real(r3, 1, "NOMV1", 0.0), i);
            const double t2 =
                winding_ratio(r4, cw, real(r4, 0, "WINDV2", 1.0), real(r4, 1, "NOMV2", 0.0), j);
            br.tap = t1 / t2;
            br.r_pu = r * t2 * t2;
            br.x_pu = x * t2 * t2;
            br.shift_deg = real(r3, 2, "ANG1", 0.0);
            br.rate_a_mva = real(r3, 3, "RATA1", 0.0);
            br.rate_b_mva = real(r3, 4, "RATB1", 0.0);
            br.rate_c_mva = real(r3, 5, "RATC1", 0.0);
            if (integer(r3, 13, "TAB1", 0) != 0)
                warn(r3.line, fmt::format("transformer {}-{}: its impedance-correction table "
                                          "TAB1 is not applied",
                                          i, j));
            const double mag1 = real(*r1, 7, "MAG1", 0.0), mag2 = real(*r1, 8, "MAG2", 0.0);
            if (mag1 != 0.0 || mag2 != 0.0) {
                if (cm != 1)
                    fail(r1->line,
                         fmt::format("transformer {}-{}: CM = {} (magnetizing data on the "
                                     "winding base) is not read; give MAG1, MAG2 with "
                                     "CM = 1",
                                     i, j, cm));
                if (br.in_service) {
                    Bus& f = bus_at(*r1, i, "I");
                    f.gs_mw += mag1 * out_.c.base_mva;
                    f.bs_mvar += mag2 * out_.c.base_mva;
                }
            }
            out_.c.branches.push_back(br);
        }
    }

    // The sections after the transformers, in the order of versions 32 and 33.
    void rest() {
        enum class Action { kSkip, kWarn, kRefuse, kSwitchedShunt };
        const std::vector<std::pair<const char*, Action>> sections = {
            {"area", Action::kSkip},
            {"two-terminal DC line", Action::kRefuse},
            {"VSC DC line", Action::kRefuse},
            {"impedance correction table", Action::kSkip},
            {"multi-terminal DC line", Action::kRefuse},
            {"multi-section line", Action::kSkip},
            {"zone", Action::kSkip},
            {"inter-area transfer", Action::kWarn},
            {"owner", Action::kSkip},
            {"FACTS device", Action::kRefuse},
            {"switched shunt", Action::kSwitchedShunt},
            {"GNE device", Action::kRefuse},
            {"induction machine", Action::kRefuse},
        };
        for (const auto& [name, action] : sections) {
            if (ended_) return;
            while (auto r = next(name)) {
                if (action == Action::kRefuse)
                    fail(r->line, fmt::format("{} data are not modelled; remove the records or "
                                              "represent them as generators or loads",
                                              name));
                if (action == Action::kWarn) warn(r->line, fmt::format("{} record skipped", name));
                if (action == Action::kSwitchedShunt) switched_shunt(*r);
            }
        }
    }

    void switched_shunt(const Record& r) {
        Bus& b = bus_at(r, integer(r, 0, "I"), "I");
        if (integer(r, 3, "STAT", 1) == 0) return;
        const double binit = real(r, 9, "BINIT", 0.0);
        b.bs_mvar += binit;
        warn(r.line,
             fmt::format("switched shunt at bus {} held at BINIT = {} Mvar", b.number, binit));
    }

    std::filesystem::path name_;
    std::vector<std::string> lines_;
    std::size_t pos_ = 0;
    int version_ = 33;
    bool ended_ = false;
    const char* current_ = "header";
    PsseCase out_;
};

}  // namespace

PsseCase parse_psse_raw(const std::string& text, const std::filesystem::path& name) {
    return RawParser(text, name).parse();
}

PsseCase read_psse_raw(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) throw core::IoError(fmt::format("cannot read PSS/E RAW file {}", file.string()));
    std::ostringstream s;
    s << in.rdbuf();
    return parse_psse_raw(s.str(), file);
}

Case read_case_file(const std::filesystem::path& file,
                    std::vector<std::string>* warnings,
                    double* base_frequency_hz) {
    if (base_frequency_hz) *base_frequency_hz = 60.0;
    std::string ext = file.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
    if (ext != ".raw") return read_matpower(file);
    PsseCase p = read_psse_raw(file);
    if (base_frequency_hz) *base_frequency_hz = p.base_frequency_hz;
    if (warnings) warnings->insert(warnings->end(), p.warnings.begin(), p.warnings.end());
    return std::move(p.c);
}

}  // namespace packetgrid::grid
