// SPDX-License-Identifier: MIT
// docs/design.md's "Modules" as the build and the sources have them: the table's "uses" of
// each module are the libraries its CMakeLists links; a module's sources include only its
// own headers and those of the modules it uses, directly or through them; and only net
// touches sockets, with Asio and Beast behind its own two headers.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include "test_support.hpp"

namespace packetgrid {
namespace {

namespace fs = std::filesystem;
using Deps = std::map<std::string, std::set<std::string>>;

fs::path modules_dir() {
    return testing::source_dir() / "src" / "packetgrid";
}

// The table of docs/design.md, "Modules": module -> what it uses ("-": nothing).
Deps design_table() {
    std::istringstream in(testing::slurp(testing::source_dir() / "docs" / "design.md"));
    Deps out;
    bool inside = false;
    const std::regex row(R"(^\| `([a-z]+)` \|.*\| ([^|]*) \|\s*$)");
    for (std::string line; std::getline(in, line);) {
        if (line.starts_with("| module | holds | uses |")) inside = true;
        if (!inside) continue;
        if (line.empty()) break;
        std::smatch m;
        if (!std::regex_match(line, m, row) || !fs::is_directory(modules_dir() / m[1].str()))
            continue;
        std::set<std::string>& uses = out[m[1]];
        std::istringstream list(m[2]);
        for (std::string u; std::getline(list, u, ',');) {
            u.erase(0, u.find_first_not_of(' '));
            u.erase(u.find_last_not_of(' ') + 1);
            if (u != "-" && !u.empty()) uses.insert(u);
        }
    }
    return out;
}

// The packetgrid:: libraries each module's CMakeLists links, public or private.
Deps cmake_links() {
    Deps out;
    const std::regex link(R"(packetgrid::([a-z]+))");
    for (const auto& e : fs::directory_iterator(modules_dir())) {
        if (!e.is_directory()) continue;
        const std::string text = testing::slurp(e.path() / "CMakeLists.txt");
        std::set<std::string>& uses = out[e.path().filename().string()];
        for (std::sregex_iterator m(text.begin(), text.end(), link), end; m != end; ++m)
            uses.insert((*m)[1]);
    }
    return out;
}

std::set<std::string> closure(const Deps& deps, const std::string& module) {
    std::set<std::string> seen{module};
    std::vector<std::string> todo{module};
    while (!todo.empty()) {
        const std::string m = todo.back();
        todo.pop_back();
        const auto it = deps.find(m);
        if (it == deps.end()) continue;
        for (const std::string& d : it->second)
            if (seen.insert(d).second) todo.push_back(d);
    }
    return seen;
}

std::vector<fs::path> sources_under(const fs::path& dir) {
    std::vector<fs::path> out;
    for (const auto& e : fs::recursive_directory_iterator(dir))
        if (e.is_regular_file() &&
            (e.path().extension() == ".cpp" || e.path().extension() == ".hpp"))
            out.push_back(e.path());
    return out;
}

TEST(Layers, TheDesignsModuleTableIsWhatTheBuildLinks) {
    const Deps table = design_table(), links = cmake_links();
    EXPECT_FALSE(table.empty()) << "docs/design.md has no module table";
    for (const auto& [module, uses] : links) {
        const auto it = table.find(module);
        ASSERT_NE(it, table.end()) << "docs/design.md's module table lacks " << module;
        EXPECT_EQ(it->second, uses) << "what " << module << " uses";
    }
    EXPECT_EQ(table.size(), links.size());
}

TEST(Layers, AModuleIncludesOnlyTheModulesItUses) {
    const Deps links = cmake_links();
    const std::regex include(R"(#include "packetgrid/([a-z]+)/)");
    for (const auto& [module, uses] : links) {
        const std::set<std::string> allowed = closure(links, module);
        for (const fs::path& file : sources_under(modules_dir() / module)) {
            const std::string text = testing::slurp(file);
            for (std::sregex_iterator m(text.begin(), text.end(), include), end; m != end; ++m)
                EXPECT_TRUE(allowed.count((*m)[1])) << file << " includes packetgrid/" << (*m)[1]
                                                    << ", which " << module << " does not use";
        }
    }
}

TEST(Layers, OnlyNetTouchesSocketsAndAsioStaysBehindItsTwoHeaders) {
    const std::regex sockets(
        R"(#include [<"](sys/socket\.h|netinet/|arpa/inet\.h|boost/asio|boost/beast|)"
        R"(packetgrid/net/detail/(asio|tls|connector)\.hpp))");
    const std::regex asio(R"(#include [<"](boost/asio|boost/beast))");
    const fs::path net = modules_dir() / "net";
    std::vector<fs::path> files;
    for (const char* dir : {"src", "apps", "python/bindings"})
        for (const fs::path& f : sources_under(testing::source_dir() / dir)) files.push_back(f);
    for (const fs::path& file : files) {
        const std::string text = testing::slurp(file);
        const bool in_net = file.string().starts_with(net.string());
        if (!in_net) {
            EXPECT_FALSE(std::regex_search(text, sockets)) << file << " touches sockets";
            continue;
        }
        const std::string name = file.filename().string();
        if (name != "asio.hpp" && name != "tls.hpp") {
            EXPECT_FALSE(std::regex_search(text, asio))
                << file << " includes Asio or Beast itself (net/detail/asio.hpp does)";
        }
    }
}

}  // namespace
}  // namespace packetgrid
