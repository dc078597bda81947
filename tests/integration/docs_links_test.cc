// The documentation holds together: the README stays a front door (at most 300 lines), and
// every relative link in README.md, CHANGELOG.md and docs/*.md names a file that exists and,
// where it has one, an anchor that is a heading of that file (GitHub's slugs).
#include <gtest/gtest.h>

#include <cctype>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

std::vector<std::string> Lines(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// GitHub's heading anchor: lower case, punctuation other than '-' and '_' dropped, spaces to '-'.
std::string Slug(const std::string& heading) {
  std::string slug;
  for (const char c : heading) {
    const auto u = static_cast<unsigned char>(c);
    if (std::isalnum(u) || c == '-' || c == '_') slug += static_cast<char>(std::tolower(u));
    else if (c == ' ') slug += '-';
    else if (u >= 0x80) slug += c;  // non-ASCII letters are kept
  }
  return slug;
}

// Calls `fn(line_number, line)` for every line outside fenced code blocks.
template <typename Fn>
void ForEachProseLine(const std::vector<std::string>& lines, Fn fn) {
  bool fence = false;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].rfind("```", 0) == 0) { fence = !fence; continue; }
    if (!fence) fn(i + 1, lines[i]);
  }
}

std::set<std::string> Anchors(const fs::path& file) {
  std::set<std::string> anchors;
  static const std::regex heading(R"(^#{1,6} (.*)$)");
  ForEachProseLine(Lines(file), [&](size_t, const std::string& line) {
    std::smatch m;
    if (std::regex_match(line, m, heading)) anchors.insert(Slug(m[1]));
  });
  return anchors;
}

std::vector<fs::path> DocumentationFiles() {
  const fs::path root(GLINT_SOURCE_DIR);
  std::vector<fs::path> files = {root / "README.md", root / "CHANGELOG.md"};
  for (const auto& e : fs::directory_iterator(root / "docs"))
    if (e.path().extension() == ".md") files.push_back(e.path());
  return files;
}

}  // namespace

TEST(Documentation, TheReadmeIsAFrontDoor) {
  const auto lines = Lines(fs::path(GLINT_SOURCE_DIR) / "README.md");
  ASSERT_FALSE(lines.empty()) << "README.md not found";
  EXPECT_LE(lines.size(), 300u) << "README.md has " << lines.size()
                                << " lines: details belong under docs/";
}

TEST(Documentation, EveryRelativeLinkResolves) {
  static const std::regex link(R"(\]\(([^)\s]+)\))");
  size_t checked = 0;
  for (const fs::path& file : DocumentationFiles()) {
    ForEachProseLine(Lines(file), [&](size_t number, const std::string& line) {
      for (auto it = std::sregex_iterator(line.begin(), line.end(), link); it != std::sregex_iterator(); ++it) {
        const std::string target = (*it)[1];
        if (target.rfind("http://", 0) == 0 || target.rfind("https://", 0) == 0) continue;
        const auto hash = target.find('#');
        const std::string path = target.substr(0, hash);
        const fs::path resolved = path.empty() ? file : file.parent_path() / path;
        ++checked;
        if (!fs::exists(resolved)) {
          ADD_FAILURE() << file.filename() << ":" << number << ": " << target << " does not exist";
          continue;
        }
        if (hash == std::string::npos || resolved.extension() != ".md") continue;
        const std::string anchor = target.substr(hash + 1);
        EXPECT_TRUE(Anchors(resolved).count(anchor))
            << file.filename() << ":" << number << ": no heading '" << anchor << "' in " << resolved.filename();
      }
    });
  }
  EXPECT_GT(checked, 20u) << "the README and docs link to each other";
}
