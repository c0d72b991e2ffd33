// SPDX-License-Identifier: MIT
#include "test_support.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>

namespace packetgrid::testing {

namespace fs = std::filesystem;

fs::path source_dir() {
    return PACKETGRID_SOURCE_DIR;
}

std::string scenario(const std::string& name) {
    return (source_dir() / "scenarios" / name).string();
}

const std::string& cli() {
    static const std::string path = PACKETGRID_CLI;
    return path;
}

std::string slurp(const fs::path& file) {
    std::ifstream in(file, std::ios::binary);
    std::ostringstream os;
    os << in.rdbuf();
    return os.str();
}

int shell(const std::string& command) {
    const int status = std::system((command + " >/dev/null 2>&1").c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string run_capture(const std::string& command, int* status) {
    FILE* p = popen((command + " 2>&1").c_str(), "r");
    std::string out;
    char buf[512];
    while (p && fgets(buf, sizeof buf, p)) out += buf;
    const int s = p ? pclose(p) : -1;
    *status = WIFEXITED(s) ? WEXITSTATUS(s) : -1;
    return out;
}

fs::path temp_dir(const std::string& name) {
    const fs::path d = fs::temp_directory_path() / (name + "-" + std::to_string(getpid()));
    fs::remove_all(d);
    return d;
}

fs::path shared_cases_dir() {
    if (const char* env = std::getenv("PACKETGRID_SHARED_CASES")) return env;
    for (fs::path dir = fs::absolute(source_dir()); !dir.empty(); dir = dir.parent_path()) {
        if (fs::exists(dir / "shared" / "cases" / "matpower")) return dir / "shared" / "cases";
        if (dir == dir.parent_path()) break;
    }
    return {};
}

std::vector<std::vector<double>> read_numeric_csv(const fs::path& file) {
    std::ifstream in(file);
    std::vector<std::vector<double>> rows;
    for (std::string line; std::getline(in, line);) {
        if (line.empty()) continue;
        std::vector<double> row;
        std::stringstream ss(line);
        for (std::string cell; std::getline(ss, cell, ',');) row.push_back(std::stod(cell));
        rows.push_back(std::move(row));
    }
    return rows;
}

}  // namespace packetgrid::testing
