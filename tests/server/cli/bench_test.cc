// The bench command runs its kernels and prints its table (no timing is checked).
#include <gtest/gtest.h>

#include <sstream>

#include "core/util/error.h"
#include "server/cli/commands.h"

namespace glint::cli {
namespace {

TEST(Bench, PrintsATableRowPerBackendAndSize) {
  std::ostringstream out, err;
  ASSERT_EQ(RunBench({"--vertices", "400", "--photos", "3,5", "--cycles", "2"}, out, err), 0);
  const std::string t = out.str();
  EXPECT_NE(t.find("streaming read bandwidth"), std::string::npos);
  EXPECT_NE(t.find("| cpu (double) | 400 | 3 |"), std::string::npos) << t;
  EXPECT_NE(t.find("| cpu (double) | 400 | 5 |"), std::string::npos) << t;
  const bool gl = t.find("GL: ") != std::string::npos;
  if (gl) EXPECT_NE(t.find("| gl (float, half samples) | 400 | 5 |"), std::string::npos) << t;
  else EXPECT_NE(err.str().find("GL skipped"), std::string::npos);
}

TEST(Bench, RejectsBadArguments) {
  std::ostringstream out, err;
  EXPECT_THROW(RunBench({"--vertices", "ten"}, out, err), InputError);
  EXPECT_THROW(RunBench({"--cycles", "1"}, out, err), InputError);
  EXPECT_THROW(RunBench({"--photos", "0"}, out, err), InputError);
}

}  // namespace
}  // namespace glint::cli
