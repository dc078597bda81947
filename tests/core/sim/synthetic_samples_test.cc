#include "core/sim/synthetic_samples.h"

#include <gtest/gtest.h>

#include "core/fit/robust_fit.h"

namespace glint {
namespace {

TEST(SyntheticSamples, ShapesAndTheModelBehindThem) {
  const SyntheticSamples s = MakeSyntheticSamples(300, 24, 7);
  ASSERT_EQ(s.geometry.NumVertices(), 300);
  ASSERT_EQ(s.photos.size(), 24u);
  for (const auto& p : s.photos) {
    ASSERT_EQ(p.rgb.size(), 300u);
    EXPECT_NEAR(p.light_dir_world.norm(), 1.0, 1e-12);
    EXPECT_GT(p.light_dir_world.z(), 0.0);
  }
  for (int v = 0; v < 300; ++v) {
    EXPECT_NEAR(s.geometry.normal_world[v].norm(), 1.0, 1e-12);
    EXPECT_GE(s.geometry.normal_world[v].z(), 0.3 - 1e-12);  // faces the camera
  }
  // Noise-free parts equal the Phong model: the fit from the truth barely moves.
  std::vector<VertexSample> vs;
  GatherVertexSamples(s.geometry, s.photos, 5, &vs);
  double cost_truth = RobustCost(vs, RobustParamsFromPhong(s.truth[5]), FitOptions{});
  EXPECT_LT(cost_truth, 24 * 3 * 0.5 * 0.03 * 0.03);  // residuals are the 1% noise
  // Same seed, same samples; another seed, others.
  const SyntheticSamples again = MakeSyntheticSamples(300, 24, 7), other = MakeSyntheticSamples(300, 24, 8);
  EXPECT_EQ(again.photos[3].rgb[10], s.photos[3].rgb[10]);
  EXPECT_NE(other.photos[3].rgb[10], s.photos[3].rgb[10]);
}

}  // namespace
}  // namespace glint
