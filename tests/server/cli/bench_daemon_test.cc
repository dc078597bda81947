// bench-daemon runs glintd as a subprocess on tiny sizes and prints its table: one row
// per path and format, figures from real requests (no timing is checked, only that the
// figures hang together).
#include <gtest/gtest.h>

#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "core/util/error.h"
#include "server/cli/bench_commands.h"

namespace glint::cli {
namespace {

std::vector<std::string> Cells(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream ss(line);
  std::string cell;
  std::getline(ss, cell, '|');  // before the first bar
  while (std::getline(ss, cell, '|')) {
    const auto b = cell.find_first_not_of(' '), e = cell.find_last_not_of(' ');
    cells.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  if (!cells.empty() && cells.back().empty()) cells.pop_back();
  return cells;
}

TEST(BenchDaemon, EveryPathAndFormatGetsARowOfFiguresThatHangTogether) {
  std::ostringstream out, err;
  ASSERT_EQ(RunBenchDaemon({"--glintd", GLINTD_BINARY, "--sizes", "96x64", "--depths", "8,16", "--colors", "mono,bayer",
                            "--vertices", "400", "--photos", "3", "--paths", "camera,raw,tiff", "--upload-frames", "2",
                            "--store-formats", "tiff,png"},
                           out, err),
            0)
      << err.str();
  const std::string t = out.str();
  EXPECT_EQ(t.rfind("glint bench-daemon --glintd", 0), 0u) << "the command that made it comes first\n" << t;
  std::stringstream lines(t);
  std::string line;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  while (std::getline(lines, line)) {  // the first table (the slowest photos' table follows it)
    if (line.rfind("| path |", 0) == 0) header = Cells(line);
    else if (!header.empty() && line.rfind("|", 0) != 0) break;
    else if (line.rfind("| camera |", 0) == 0 || line.rfind("| raw |", 0) == 0 || line.rfind("| tiff |", 0) == 0)
      rows.push_back(Cells(line));
  }
  ASSERT_EQ(header.size(), 27u) << t;
  ASSERT_EQ(rows.size(), 20u) << "camera and raw stored as tiff and png, tiff as sent; 2 depths x mono and Bayer\n"
                               << t;
  auto col = [&](const char* name) {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return i;
    ADD_FAILURE() << "no column " << name;
    return std::size_t{0};
  };
  int bayer = 0;
  std::map<std::string, int> stored_as;
  for (const auto& r : rows) {
    ASSERT_EQ(r.size(), header.size()) << t;
    SCOPED_TRACE(r[0] + " " + r[2]);
    EXPECT_EQ(r[col("frame")], "96x64 (96x64)");
    EXPECT_EQ(r[col("vertices")], "400");
    EXPECT_EQ(r[col("photos")], "3");
    const double median = std::stod(r[col("suggestion median")]), p95 = std::stod(r[col("suggestion p95")]),
                 max = std::stod(r[col("suggestion max")]);
    const double median_201 = std::stod(r[col("201 median")]), p95_201 = std::stod(r[col("201 p95")]);
    const double sample = std::stod(r[col("sample")]), plan = std::stod(r[col("plan")]);
    const double store = std::stod(r[col("store")]);
    EXPECT_GT(median, 0);
    EXPECT_LE(median, p95);
    EXPECT_LE(p95, max);
    EXPECT_LE(median_201, p95_201);
    EXPECT_GT(sample, 0) << "the fit sampled each photo";
    EXPECT_GT(plan, 0) << "a suggestion was computed for each photo";
    EXPECT_GE(median + 1, sample) << "the suggestion came after the fit sampled the photo";
    EXPECT_GE(median + 1, plan) << "the suggestion came after it was planned";
    EXPECT_GT(store, 0) << "each photo was stored";
    EXPECT_GE(median_201 + 1, store) << "the 201 waited for the store";
    // Each part is below the store photo by photo, so its median is below the store's
    // (medians of parts need not add up to the median of the whole).
    for (const char* part : {"encode", "sha256", "write", "fsync"})
      EXPECT_LE(std::stod(r[col(part)]), store + 0.1) << part << " is a part of store";
    if (r[0] == "tiff") EXPECT_EQ(std::stod(r[col("encode")]), 0) << "an uploaded file is stored as sent";
    if (r[0] == "camera") EXPECT_EQ(std::stod(r[col("body read")]), 0) << "a capture has no body to read";
    else EXPECT_LE(std::stod(r[col("body read")]), std::stod(r[col("receive")]) + 0.1) << "a part of receive";
    const std::string stored = r[col("stored as")];
    EXPECT_TRUE(r[0] == "tiff" ? stored == "as sent" : stored == "tiff" || stored == "png") << stored;
    stored_as[r[0] + " " + stored] += 1;
    EXPECT_GE(std::stod(r[col("session setup s")]), 0);
    if (r[0] == "camera") EXPECT_GT(std::stod(r[col("camera")]), 0) << "the sim camera rendered each frame";
    else EXPECT_EQ(std::stod(r[col("camera")]), 0) << "uploads have no camera time";
    if (r[2].rfind("Bayer", 0) == 0) ++bayer;
    else EXPECT_TRUE(r[2] == "Mono8" || r[2] == "Mono16") << r[2];
  }
  EXPECT_EQ(bayer, 10);
  EXPECT_EQ(stored_as, (std::map<std::string, int>{
                           {"camera png", 4}, {"camera tiff", 4}, {"raw png", 4}, {"raw tiff", 4}, {"tiff as sent", 4}}));
}

TEST(BenchDaemon, WithoutBackgroundConvergenceEveryPhotoStillGetsItsSuggestion) {
  std::ostringstream out, err;
  ASSERT_EQ(RunBenchDaemon({"--glintd", GLINTD_BINARY, "--sizes", "96x64", "--vertices", "400", "--photos", "2",
                            "--paths", "camera", "--background", "none"},
                           out, err),
            0)
      << err.str();
  const std::string t = out.str();
  EXPECT_NE(t.find("background convergence between photos off"), std::string::npos) << t;
  EXPECT_NE(t.find("| camera | 96x64 (96x64) | Mono16 | tiff | 400 | 2 |"), std::string::npos) << t;
}

TEST(BenchDaemon, BadOptionsAreInputErrors) {
  std::ostringstream out, err;
  EXPECT_THROW(RunBenchDaemon({"--glintd", GLINTD_BINARY, "--paths", "carrier-pigeon"}, out, err), InputError);
  EXPECT_THROW(RunBenchDaemon({"--glintd", GLINTD_BINARY, "--sizes", "13x7"}, out, err), InputError);
  EXPECT_THROW(RunBenchDaemon({"--glintd", GLINTD_BINARY, "--depths", "12"}, out, err), InputError);
  EXPECT_THROW(RunBenchDaemon({"--glintd", "/no/such/glintd"}, out, err), InputError);
  EXPECT_THROW(RunBenchDaemon({"--glintd", GLINTD_BINARY, "--photos", "4", "--upload-frames", "5"}, out, err),
               InputError);
  EXPECT_THROW(RunBenchDaemon({"--glintd", GLINTD_BINARY, "--store-formats", "jpeg"}, out, err), InputError);
  EXPECT_THROW(RunBenchDaemon({"--glintd", GLINTD_BINARY, "--background", "sometimes"}, out, err), InputError);
}

}  // namespace
}  // namespace glint::cli
