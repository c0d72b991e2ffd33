// SPDX-License-Identifier: MIT
#include "packetgrid/phasor/dyr_reader.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "packetgrid/core/errors.hpp"

namespace packetgrid::phasor {

namespace {

struct Token {
    std::string text;
    bool quoted = false;
    int line = 0;
};

std::string squeezed_upper(std::string s) {
    s.erase(std::remove_if(s.begin(), s.end(), [](unsigned char c) { return std::isspace(c); }),
            s.end());
    std::transform(s.begin(), s.end(), s.begin(),
                   [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
    return s;
}

std::string squeezed(std::string s) {
    s.erase(std::remove_if(s.begin(), s.end(), [](unsigned char c) { return std::isspace(c); }),
            s.end());
    return s;
}

// Splits the file into records at '/', each a list of tokens (blank- or comma-separated,
// single-quoted strings kept whole). "//" and "@!" start comments to the end of the line.
std::vector<std::vector<Token>> tokenize(const std::string& text, const std::string& file) {
    std::vector<std::vector<Token>> records;
    std::vector<Token> cur;
    int line = 1;
    std::size_t i = 0;
    while (i < text.size()) {
        const char c = text[i];
        if (c == '\n') {
            ++line;
            ++i;
        } else if (std::isspace(static_cast<unsigned char>(c)) || c == ',') {
            ++i;
        } else if ((c == '/' && i + 1 < text.size() && text[i + 1] == '/') ||
                   (c == '@' && i + 1 < text.size() && text[i + 1] == '!')) {
            while (i < text.size() && text[i] != '\n') ++i;
        } else if (c == '/') {
            if (!cur.empty()) records.push_back(std::move(cur));
            cur.clear();
            ++i;
        } else if (c == '\'' || c == '"') {
            const std::size_t end = text.find(c, i + 1);
            if (end == std::string::npos || text.find('\n', i + 1) < end)
                throw core::ConfigError(
                    fmt::format("{}:{}: unterminated quoted string in a DYR record", file, line));
            cur.push_back({text.substr(i + 1, end - i - 1), true, line});
            i = end + 1;
        } else {
            const std::size_t start = i;
            while (i < text.size() && !std::isspace(static_cast<unsigned char>(text[i])) &&
                   text[i] != ',' && text[i] != '/' && text[i] != '\'')
                ++i;
            cur.push_back({text.substr(start, i - start), false, line});
        }
    }
    if (!cur.empty())
        throw core::ConfigError(
            fmt::format("{}:{}: the last DYR record ('{}' ...) is not ended by '/'", file,
                        cur.front().line, cur.size() > 1 ? cur[1].text : cur[0].text));
    return records;
}

bool to_number(const std::string& s, double* out) {
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(s.c_str(), &end);
    if (end == s.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(v)) return false;
    *out = v;
    return true;
}

}  // namespace

DyrFile parse_dyr(const std::string& text, const std::filesystem::path& name) {
    DyrFile f;
    f.source = name;
    const std::string file = name.string();
    for (const std::vector<Token>& rec : tokenize(text, file)) {
        const int line = rec.front().line;
        if (rec.size() < 2)
            throw core::ConfigError(fmt::format(
                "{}:{}: DYR record '{}' has no model name (expected BUS 'MODEL' ID ... /)", file,
                line, rec.front().text));
        const std::string model = squeezed_upper(rec[1].text);
        if (model == "TOGGLE") {
            double t = 0.0;
            if (rec.size() != 4 || !to_number(rec[3].text, &t))
                throw core::ConfigError(fmt::format(
                    "{}:{}: a Toggle record is MODEL 'Toggle' NAME T / (ANDES's event format)",
                    file, line));
            f.toggles.push_back({rec[0].text, squeezed(rec[2].text), t, line});
            continue;
        }
        DyrRecord r;
        r.model = model;
        r.line = line;
        double bus = 0.0;
        if (!to_number(rec[0].text, &bus) || bus != std::floor(bus) || bus <= 0.0 || bus > 2e9)
            throw core::ConfigError(
                fmt::format("{}:{}: DYR record '{}': the bus '{}' is not a positive integer", file,
                            line, model, rec[0].text));
        r.bus = static_cast<int>(bus);
        if (rec.size() < 3)
            throw core::ConfigError(fmt::format("{}:{}: DYR record {} '{}' has no machine id", file,
                                                line, r.bus, model));
        r.id = squeezed(rec[2].text);
        for (std::size_t k = 3; k < rec.size(); ++k) {
            double v = 0.0;
            if (!to_number(rec[k].text, &v))
                throw core::ConfigError(fmt::format(
                    "{}:{}: DYR record {} '{}' '{}': parameter {} = '{}' is not a number", file,
                    rec[k].line, r.bus, model, r.id, k - 2, rec[k].text));
            r.params.push_back(v);
        }
        f.records.push_back(std::move(r));
    }
    return f;
}

DyrFile read_dyr(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) throw core::IoError(fmt::format("cannot read DYR file {}", file.string()));
    std::ostringstream s;
    s << in.rdbuf();
    return parse_dyr(s.str(), file);
}

}  // namespace packetgrid::phasor
