// The ColorChecker reference: the built-in table equals ArgyllCMS's file, and the
// CGATS reader names what is wrong in a malformed file.
#include "core/calib/color_reference.h"

#include <gtest/gtest.h>

#include "core/util/error.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

TEST(ColorReference, BuiltInTableEqualsArgyllsFile) {
  GLINT_SHARED_FILE_OR_SKIP(cie, "colorchecker/reference/ColorChecker.cie");
  const ChartLab file = ReadCgatsLab(cie);
  for (int i = 0; i < 24; ++i)
    EXPECT_LT((file[i] - ColorCheckerReferenceLabD50()[i]).norm(), 1e-9) << ColorCheckerPatchName(i);
}

TEST(ColorReference, PatchNames) {
  EXPECT_EQ(ColorCheckerPatchName(0), "A01");
  EXPECT_EQ(ColorCheckerPatchName(5), "A06");
  EXPECT_EQ(ColorCheckerPatchName(23), "D06");
}

TEST(ColorReference, MalformedFilesAreNamed) {
  glint::testing::TempDir tmp;
  const std::string head = "BEGIN_DATA_FORMAT\nSAMPLE_ID LAB_L LAB_A LAB_B\nEND_DATA_FORMAT\nBEGIN_DATA\n";
  glint::testing::WriteTextFile(tmp.File("missing.cie"), head + "A01 37.99 13.56 14.06\nEND_DATA\n");
  try {
    ReadCgatsLab(tmp.File("missing.cie"));
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("A02 is missing"), std::string::npos) << e.what();
  }
  glint::testing::WriteTextFile(tmp.File("bad.cie"), head + "A01 37.99 x 14.06\nEND_DATA\n");
  try {
    ReadCgatsLab(tmp.File("bad.cie"));
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.cie:5"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReadCgatsLab(tmp.File("absent.cie")), InputError);
}

}  // namespace
}  // namespace glint
