// SPDX-License-Identifier: MIT
// The repository stands alone: no file names a document outside it or an absolute machine
// path, and every "docs/<page>.md, "<section>"" reference points at a heading that exists.
#include <gtest/gtest.h>

#include <filesystem>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "test_support.hpp"

namespace packetgrid {
namespace {

namespace fs = std::filesystem;

// The project's own text files: sources, docs, scenarios, scripts, build files.
std::vector<fs::path> project_files() {
    std::vector<fs::path> out;
    const fs::path root = testing::source_dir();
    for (const char* dir :
         {"src", "apps", "tests", "bench", "docs", "scenarios", "tools", "cmake", "data"})
        for (const auto& e : fs::recursive_directory_iterator(root / dir)) {
            if (!e.is_regular_file()) continue;
            const std::string ext = e.path().extension().string();
            if (ext == ".cpp" || ext == ".hpp" || ext == ".md" || ext == ".toml" || ext == ".sh" ||
                ext == ".py" || ext == ".cmake" || ext == ".in" ||
                e.path().filename() == "CMakeLists.txt")
                out.push_back(e.path());
        }
    for (const char* f : {"README.md", "CMakeLists.txt", ".ci/run"}) out.push_back(root / f);
    return out;
}

// A file's text with line breaks and comment markers folded, so that a reference wrapped
// over two comment lines reads as one.
std::string folded(const fs::path& file) {
    std::string text = testing::slurp(file), out;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) {
        std::size_t i = line.find_first_not_of(" \t");
        if (i == std::string::npos) continue;
        while (i < line.size() && (line[i] == '/' || line[i] == '#' || line[i] == '*')) ++i;
        out += ' ' + line.substr(i);
    }
    return out;
}

std::set<std::string> headings(const fs::path& doc) {
    std::set<std::string> out;
    std::istringstream in(testing::slurp(doc));
    for (std::string line; std::getline(in, line);) {
        if (line.empty() || line[0] != '#') continue;
        std::string h = line.substr(line.find_first_not_of('#'));
        h.erase(0, h.find_first_not_of(' '));
        std::string plain;
        for (char c : h)
            if (c != '`') plain += c;
        out.insert(plain);
    }
    return out;
}

TEST(Docs, NothingNamesAFileOutsideTheRepositoryOrAMachinePath) {
    // The team's design page and research notes live beside the repository, not in it;
    // spelled in pieces here so that this file does not name them either.
    const std::string notes = std::string("notes") + "/";
    const std::vector<std::string> outside = {std::string("DESIGN") + ".md",
                                              notes + "pem.md",
                                              notes + "grid.md",
                                              notes + "mpc.md",
                                              notes + "ecosystem.md",
                                              std::string("/") + "work/",
                                              std::string("/") + "root/",
                                              std::string("/") + "home/"};
    for (const auto& f : project_files()) {
        const std::string text = testing::slurp(f);
        for (const auto& o : outside)
            EXPECT_EQ(text.find(o), std::string::npos) << f << " names " << o;
    }
}

TEST(Docs, EverySectionReferenceNamesAHeadingThatExists) {
    const std::regex ref(R"(docs/([a-z_]+)\.md,? +\"([^\"]+)\")");
    int checked = 0;
    for (const auto& f : project_files()) {
        const std::string text = folded(f);
        for (auto it = std::sregex_iterator(text.begin(), text.end(), ref);
             it != std::sregex_iterator(); ++it) {
            const fs::path doc = testing::source_dir() / "docs" / ((*it)[1].str() + ".md");
            ASSERT_TRUE(fs::exists(doc)) << f << " cites " << doc;
            // Folded lines leave double spaces where a reference was wrapped.
            const std::string section = std::regex_replace((*it)[2].str(), std::regex(" +"), " ");
            bool found = false;
            for (const auto& h : headings(doc)) found |= h.rfind(section, 0) == 0;
            EXPECT_TRUE(found) << f << " cites " << doc.filename() << " \"" << section
                               << "\", which is not a heading there";
            ++checked;
        }
    }
    EXPECT_GT(checked, 30);  // the references exist, and the pattern finds them
}

}  // namespace
}  // namespace packetgrid
