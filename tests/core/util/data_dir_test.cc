// Tests of core/util/data_dir.h: the shared data folder comes from the environment.
#include "core/util/data_dir.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

namespace glint {
namespace {

TEST(SharedDataDir, EnvironmentWinsOverTheBuildDefault) {
  const char* old = std::getenv("GLINT_SHARED_DATA_DIR");
  const std::string saved = old ? old : "";
  ::setenv("GLINT_SHARED_DATA_DIR", "/some/where/data", 1);
  EXPECT_EQ(SharedDataDir(), "/some/where/data");
  ::setenv("GLINT_SHARED_DATA_DIR", "", 1);
  const std::string fallback = SharedDataDir();
  EXPECT_FALSE(fallback.empty()) << "an empty variable falls back to the build default";
  EXPECT_NE(fallback, "/some/where/data");
  if (old) ::setenv("GLINT_SHARED_DATA_DIR", saved.c_str(), 1);
  else ::unsetenv("GLINT_SHARED_DATA_DIR");
}

}  // namespace
}  // namespace glint
