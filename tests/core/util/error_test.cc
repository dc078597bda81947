// Tests of core/util/error.h: InputError and the GLINT_THROW_INPUT / GLINT_CHECK_INPUT macros.
#include "core/util/error.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace glint
