// Tests of core/util/color.h: the sRGB transfer functions.
#include "core/util/color.h"

#include <gtest/gtest.h>

namespace glint {
namespace {

TEST(Srgb, KnownValues) {
  EXPECT_EQ(SrgbToLinear(0.0), 0.0);
  EXPECT_DOUBLE_EQ(SrgbToLinear(1.0), 1.0);
  EXPECT_NEAR(SrgbToLinear(128 / 255.0), 0.2158605, 1e-7);
  EXPECT_NEAR(SrgbToLinear(0.04045), 0.04045 / 12.92, 1e-15) << "the linear toe";
  EXPECT_NEAR(SrgbToLinear(0.5), 0.21404114, 1e-8);
  EXPECT_NEAR(LinearToSrgb(0.0031308), 0.0031308 * 12.92, 1e-12);
  EXPECT_NEAR(LinearToSrgb(0.2158605), 128 / 255.0, 1e-7);
}

TEST(Srgb, RoundTripContinuousAndMonotone) {
  double prev = -1;
  for (int i = 0; i <= 1000; ++i) {
    const double v = i / 1000.0;
    const double lin = SrgbToLinear(v);
    EXPECT_NEAR(LinearToSrgb(lin), v, 1e-12) << v;
    EXPECT_GT(lin, prev) << v;
    prev = lin;
  }
  // The two pieces meet at the threshold (continuity within the standard's rounding).
  EXPECT_NEAR(0.04045 / 12.92, std::pow((0.04045 + 0.055) / 1.055, 2.4), 1e-7);
}

TEST(Srgb, LinearToSrgbClamps) {
  EXPECT_EQ(LinearToSrgb(-0.5), 0.0);
  EXPECT_DOUBLE_EQ(LinearToSrgb(3.0), 1.0);
}

}  // namespace
}  // namespace glint
