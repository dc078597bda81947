// bench-latency runs a small session and prints its tables (no timing is checked).
#include <gtest/gtest.h>

#include <cstdio>
#include <sstream>

#include "core/util/error.h"
#include "server/cli/commands.h"

namespace glint::cli {
namespace {

// The foreground model's distance to the converged one: printed for the first photos
// and the rest, and small once the session has photos (every vertex's step then stays
// within the bounds, and the background refit has little to move).
TEST(BenchLatency, PrintsTheStagesAndTheForegroundModelsDistanceToTheConvergedOne) {
  for (const char* past_bounds : {"provisional", "verify"}) {
    SCOPED_TRACE(past_bounds);
    std::ostringstream out, err;
    ASSERT_EQ(RunBenchLatency({"--resolution", "40", "--photos", "16", "--image", "96", "--planner", "bins",
                               "--backend", "cpu-simd", "--steps", "1", "--past-bounds", past_bounds, "--per-photo"},
                              out, err),
              0);
    const std::string t = out.str();
    EXPECT_NE(t.find("| refine the model"), std::string::npos) << t;
    EXPECT_NE(t.find("| 16 |"), std::string::npos) << "a row per photo\n" << t;
    const std::size_t late = t.find("foreground model against the converged one after the background refit, photos 9 on");
    ASSERT_NE(late, std::string::npos) << t;
    ASSERT_NE(t.find("foreground model against the converged one after the background refit, photos 1-8"),
              std::string::npos) << t;
    double median = -1, p95 = -1;
    const std::size_t at = t.find("albedo |d| median", late);
    ASSERT_NE(at, std::string::npos);
    ASSERT_EQ(std::sscanf(t.c_str() + at, "albedo |d| median %lf, p95 %lf", &median, &p95), 2) << t.substr(at, 80);
    EXPECT_GE(median, 0);
    EXPECT_LT(median, 0.01) << t;
    EXPECT_LE(median, p95);
  }
  std::ostringstream out, err;
  EXPECT_THROW(RunBenchLatency({"--resolution", "40", "--photos", "4", "--past-bounds", "sometimes"}, out, err),
               InputError);
}

}  // namespace
}  // namespace glint::cli
