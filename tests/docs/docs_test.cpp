// The documentation against the repository: the folders of the "paper
// section → folder" table of docs/ARCHITECTURE.md exist, every repository
// path written in docs/ARCHITECTURE.md and docs/RESULTS.md exists, and no
// text file of the repository points at files outside it (a clone has only
// the repository). Plain C++ and std::filesystem, no pbd library.
// PBD_SOURCE_DIR is the repository root (a string literal from CMake).

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#ifndef PBD_SOURCE_DIR
#error "PBD_SOURCE_DIR must be defined as the repository root"
#endif

namespace {

namespace fs = std::filesystem;

const fs::path kRoot{PBD_SOURCE_DIR};

// Top-level folders a repository path in the documents starts with.
constexpr std::array<std::string_view, 12> kPathPrefixes = {
    "api/", "bundle/",   "store/", "learning/", "perception/", "planning/",
    "sim/", "services/", "tests/", "deploy/",   "docs/",       "data/"};

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

std::string trim(std::string_view s) {
  std::size_t b = 0;
  std::size_t e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b])) != 0) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1])) != 0) --e;
  return std::string(s.substr(b, e - b));
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

// The text with every fenced code block (``` ... ```) blanked out, line
// structure kept: commands and diagrams are not prose paths.
std::string without_fenced_blocks(const std::string& text) {
  std::string out;
  bool fenced = false;
  for (const auto& line : split_lines(text)) {
    const bool fence = trim(line).rfind("```", 0) == 0;
    if (fence) fenced = !fenced;
    if (!fence && !fenced) out += line;
    out += '\n';
  }
  return out;
}

// Inline code spans of Markdown text: a run of n backticks up to the next
// run of exactly n backticks (spans may cross line breaks). An opening run
// without a closing one is literal text.
std::vector<std::string> code_spans(const std::string& text) {
  std::vector<std::string> spans;
  std::size_t i = 0;
  const auto run_at = [&](std::size_t pos) {
    std::size_t n = 0;
    while (pos + n < text.size() && text[pos + n] == '`') ++n;
    return n;
  };
  while (i < text.size()) {
    if (text[i] != '`') {
      ++i;
      continue;
    }
    const std::size_t n = run_at(i);
    std::size_t j = i + n;
    std::size_t close = std::string::npos;
    while (j < text.size()) {
      if (text[j] == '`') {
        const std::size_t m = run_at(j);
        if (m == n) {
          close = j;
          break;
        }
        j += m;
      } else {
        ++j;
      }
    }
    if (close == std::string::npos) {
      i += n;
      continue;
    }
    spans.push_back(text.substr(i + n, close - i - n));
    i = close + n;
  }
  return spans;
}

bool has_path_prefix(std::string_view s) {
  return std::any_of(kPathPrefixes.begin(), kPathPrefixes.end(),
                     [&](std::string_view p) { return s.rfind(p, 0) == 0; });
}

// The repository path a code span names, or "" when it names none: its
// first word, if that starts with one of the top-level folders and is not a
// pattern or placeholder ('<', '*', '{' or "...").
std::string repository_path(const std::string& span) {
  const std::string t = trim(span);
  std::string word = t.substr(0, t.find_first_of(" \t\r\n"));
  if (!has_path_prefix(word)) return "";
  if (word.find_first_of("<*{") != std::string::npos || word.find("...") != std::string::npos)
    return "";
  return word;
}

// Cells of a Markdown table row "| a | b |" → {"a", "b"}.
std::vector<std::string> table_cells(const std::string& row) {
  std::string r = trim(row);
  if (!r.empty() && r.front() == '|') r.erase(0, 1);
  if (!r.empty() && r.back() == '|') r.pop_back();
  std::vector<std::string> cells;
  std::size_t start = 0;
  for (;;) {
    const std::size_t bar = r.find('|', start);
    cells.push_back(trim(std::string_view(r).substr(
        start, bar == std::string::npos ? std::string::npos : bar - start)));
    if (bar == std::string::npos) break;
    start = bar + 1;
  }
  return cells;
}

bool is_table_row(const std::string& line) { return trim(line).rfind('|', 0) == 0; }

bool is_separator_row(const std::string& line) {
  const std::string t = trim(line);
  return !t.empty() && t.find_first_not_of("|-: ") == std::string::npos &&
         t.find('-') != std::string::npos;
}

struct PaperTable {
  bool found = false;
  std::size_t folder_column = 0;
  std::size_t section_column = 0;
  std::vector<std::vector<std::string>> rows;
};

// The table whose header row has the cells "paper", "section" and "folder".
PaperTable find_paper_table(const std::string& markdown) {
  PaperTable table;
  const auto lines = split_lines(without_fenced_blocks(markdown));
  for (std::size_t i = 0; i + 1 < lines.size(); ++i) {
    if (!is_table_row(lines[i]) || !is_separator_row(lines[i + 1])) continue;
    const auto header = table_cells(lines[i]);
    std::size_t paper = header.size();
    std::size_t section = header.size();
    std::size_t folder = header.size();
    for (std::size_t c = 0; c < header.size(); ++c) {
      const std::string h = lower(header[c]);
      if (h == "paper") paper = c;
      if (h == "section") section = c;
      if (h == "folder") folder = c;
    }
    if (paper == header.size() || section == header.size() || folder == header.size()) continue;
    table.found = true;
    table.folder_column = folder;
    table.section_column = section;
    for (std::size_t j = i + 2; j < lines.size() && is_table_row(lines[j]); ++j) {
      table.rows.push_back(table_cells(lines[j]));
    }
    break;
  }
  return table;
}

TEST(DocsTest, PaperSectionTableNamesExistingFolders) {
  const fs::path doc = kRoot / "docs" / "ARCHITECTURE.md";
  ASSERT_TRUE(fs::is_regular_file(doc)) << doc;
  const PaperTable table = find_paper_table(read_file(doc));
  ASSERT_TRUE(table.found) << "no table with a header row | paper | section | ... | folder | in "
                           << doc;
  EXPECT_GE(table.rows.size(), 10U) << "the paper section → folder table has too few rows";
  for (std::size_t r = 0; r < table.rows.size(); ++r) {
    const auto& row = table.rows[r];
    const std::string where =
        "row " + std::to_string(r + 1) + " of the paper section → folder table";
    ASSERT_GT(row.size(), table.folder_column) << where << " has too few cells";
    EXPECT_NE(row[table.section_column].find("\u00a7"), std::string::npos)
        << where << ": the section \"" << row[table.section_column] << "\" has no § number";
    const auto folders = code_spans(row[table.folder_column]);
    EXPECT_FALSE(folders.empty()) << where << " names no `folder/`";
    for (const auto& f : folders) {
      EXPECT_TRUE(!f.empty() && f.back() == '/')
          << where << ": `" << f << "` is not written as a folder (`dir/`)";
      EXPECT_TRUE(fs::is_directory(kRoot / f))
          << where << ": `" << f << "` is not a folder of the repository";
    }
    // Any other repository path in the row is a folder too.
    for (std::size_t c = 0; c < row.size(); ++c) {
      if (c == table.folder_column) continue;
      for (const auto& span : code_spans(row[c])) {
        const std::string p = repository_path(span);
        if (!p.empty()) {
          EXPECT_TRUE(fs::is_directory(kRoot / p)) << where << ": `" << p << "` is not a folder";
        }
      }
    }
  }
}

TEST(DocsTest, RepositoryPathsInArchitectureAndResultsExist) {
  for (const char* name : {"ARCHITECTURE.md", "RESULTS.md"}) {
    const fs::path doc = kRoot / "docs" / name;
    ASSERT_TRUE(fs::is_regular_file(doc)) << doc;
    std::size_t checked = 0;
    for (const auto& span : code_spans(without_fenced_blocks(read_file(doc)))) {
      const std::string p = repository_path(span);
      if (p.empty()) continue;
      ++checked;
      std::error_code ec;
      EXPECT_TRUE(fs::exists(kRoot / p, ec))
          << "docs/" << name << " names `" << p << "`, which does not exist";
    }
    EXPECT_GT(checked, 0U) << "docs/" << name << " names no repository path at all";
  }
}

TEST(DocsTest, NoTextFileRefersOutsideTheRepository) {
  // Assembled here so that this file does not hold the strings it looks for.
  const std::string parent_shared = std::string("..") + "/" + "shared";
  const std::string shared_design = std::string("shared") + "/" + "DESIGN";
  constexpr std::uintmax_t kMaxBytes = std::uintmax_t{2} * 1024 * 1024;

  std::vector<std::string> offenders;
  std::size_t files = 0;
  std::error_code ec;
  fs::recursive_directory_iterator it(kRoot, fs::directory_options::skip_permission_denied, ec);
  ASSERT_FALSE(ec) << kRoot << ": " << ec.message();
  for (; it != fs::recursive_directory_iterator(); it.increment(ec)) {
    ASSERT_FALSE(ec) << ec.message();
    const fs::directory_entry& entry = *it;
    const std::string name = entry.path().filename().string();
    if (entry.is_symlink()) {
      if (entry.is_directory()) it.disable_recursion_pending();
      continue;
    }
    if (entry.is_directory()) {
      const bool top = it.depth() == 0;
      if (name == ".git" || (top && (name.rfind("build", 0) == 0 || name == "data"))) {
        it.disable_recursion_pending();
      }
      continue;
    }
    if (!entry.is_regular_file() || entry.file_size() > kMaxBytes) continue;
    const std::string text = read_file(entry.path());
    if (text.find('\0') != std::string::npos) continue;  // binary
    ++files;
    if (text.find(parent_shared) != std::string::npos ||
        text.find(shared_design) != std::string::npos) {
      offenders.push_back(entry.path().lexically_relative(kRoot).string());
    }
  }
  ASSERT_FALSE(ec) << "walking " << kRoot << ": " << ec.message();
  EXPECT_GT(files, 100U) << "walked too few files under " << kRoot;
  std::string list;
  for (const auto& o : offenders) list += "\n  " + o;
  EXPECT_TRUE(offenders.empty()) << "files that refer to " << parent_shared << " or "
                                 << shared_design << " (not in a clone of the repository):" << list;
}

}  // namespace
