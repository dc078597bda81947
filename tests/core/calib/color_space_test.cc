// Colour-space conversions: whites, round trips, and the known sRGB primaries in Lab.
#include "core/calib/color_space.h"

#include <gtest/gtest.h>

namespace glint {
namespace {

TEST(ColorSpace, WhiteIsLightnessHundredInBothWhites) {
  const Eigen::Vector3d lab = LabD50FromLinearSrgb(Eigen::Vector3d::Ones());
  EXPECT_NEAR(lab.x(), 100.0, 1e-2);
  EXPECT_NEAR(lab.y(), 0.0, 2e-2);
  EXPECT_NEAR(lab.z(), 0.0, 2e-2);
  const Eigen::Vector3d lab65 = LabFromXyz(XyzD65FromLinearSrgb(Eigen::Vector3d::Ones()), WhiteD65());
  EXPECT_NEAR(lab65.x(), 100.0, 1e-2);
  EXPECT_NEAR(lab65.y(), 0.0, 2e-2);
  EXPECT_NEAR(lab65.z(), 0.0, 2e-2);
}

TEST(ColorSpace, SrgbRedHasItsPublishedLab) {
  // sRGB red: Lab (D65) 53.24, 80.09, 67.20; Lab (D50, Bradford) 54.29, 80.80, 69.89.
  const Eigen::Vector3d red(1, 0, 0);
  const Eigen::Vector3d d65 = LabFromXyz(XyzD65FromLinearSrgb(red), WhiteD65());
  EXPECT_NEAR(d65.x(), 53.24, 0.02);
  EXPECT_NEAR(d65.y(), 80.09, 0.05);
  EXPECT_NEAR(d65.z(), 67.20, 0.05);
  const Eigen::Vector3d d50 = LabD50FromLinearSrgb(red);
  EXPECT_NEAR(d50.x(), 54.29, 0.05);
  EXPECT_NEAR(d50.y(), 80.80, 0.1);
  EXPECT_NEAR(d50.z(), 69.89, 0.1);
}

TEST(ColorSpace, RoundTripsIncludingDarkColours) {
  for (const Eigen::Vector3d& rgb : {Eigen::Vector3d(0.2, 0.5, 0.9), Eigen::Vector3d(0.001, 0.002, 0.0005),
                                    Eigen::Vector3d(0.9, 0.1, 0.05)}) {
    EXPECT_LT((LinearSrgbFromLabD50(LabD50FromLinearSrgb(rgb)) - rgb).norm(), 1e-9);
    EXPECT_LT((LinearSrgbFromXyzD65(XyzD65FromLinearSrgb(rgb)) - rgb).norm(), 1e-9);
  }
}

}  // namespace
}  // namespace glint
