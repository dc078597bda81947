// Tests of core/util/error.h: InputError, the GLINT_THROW_INPUT / GLINT_CHECK_INPUT macros,
// and GLINT_CHECK (on in every build type: file:line, the condition, the message, abort).
#include "core/util/error.h"

#include <gtest/gtest.h>

#include <csignal>
#include <string>

namespace glint {
namespace {

TEST(InputError, MacrosFormatTheMessage) {
  try {
    GLINT_THROW_INPUT("lights.lp:" << 4 << ": zero direction for photo " << std::string("a.png"));
    ADD_FAILURE() << "no exception";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "lights.lp:4: zero direction for photo a.png");
  }
  int evaluated = 0;
  EXPECT_NO_THROW(GLINT_CHECK_INPUT(true, "never " << ++evaluated));
  EXPECT_EQ(evaluated, 0) << "the message is built only on failure";
  EXPECT_THROW(GLINT_CHECK_INPUT(1 + 1 == 3, "math"), InputError);
  // An InputError is a runtime_error, so generic handlers catch it.
  EXPECT_THROW(GLINT_CHECK_INPUT(false, "x"), std::runtime_error);
  // The macros are single statements.
  if (false) GLINT_CHECK_INPUT(false, "dangling");
  else SUCCEED();
}

TEST(GlintCheck, PassingChecksDoNothingAndBuildNoMessage) {
  int evaluated = 0;
  GLINT_CHECK(1 + 1 == 2);
  GLINT_CHECK(true, "never " << ++evaluated);
  EXPECT_EQ(evaluated, 0);
  // Single statements, like the input macros.
  if (false) GLINT_CHECK(false);
  else SUCCEED();
  if (false) GLINT_CHECK(false, "dangling");
  else SUCCEED();
}

// Death tests fork: the threadsafe style re-runs the test body in the child.
class GlintCheckDeathTest : public ::testing::Test {
 protected:
  void SetUp() override { ::testing::FLAGS_gtest_death_test_style = "threadsafe"; }
};

int CheckedIndex(int k, int n) {
  GLINT_CHECK(k >= 0 && k < n, "photo " << k << " of " << n);
  return k;
}

TEST_F(GlintCheckDeathTest, AFailingCheckNamesFileLineConditionAndMessageThenAborts) {
  // Also in this (RelWithDebInfo, NDEBUG) build: the check is never compiled out.
  EXPECT_DEATH(CheckedIndex(7, 3), "error_test\\.cc:[0-9]+: check failed: k >= 0 && k < n: photo 7 of 3");
  EXPECT_DEATH(GLINT_CHECK(2 + 2 == 5), "error_test\\.cc:[0-9]+: check failed: 2 \\+ 2 == 5");
  EXPECT_EXIT(GLINT_CHECK(false, "x"), ::testing::KilledBySignal(SIGABRT), "check failed");
  EXPECT_EQ(CheckedIndex(2, 3), 2);
}

}  // namespace
}  // namespace glint
