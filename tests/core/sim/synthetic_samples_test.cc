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

TEST(SyntheticSamples, AVertexsValuesDependOnItsIndexAloneNotOnTheSplit) {
  // Random streams per fixed block of vertices: the first 5000 vertices of a 9000-vertex
  // scene are those of a 5000-vertex one, whatever the threads' chunks were (a stream
  // per chunk made the scene depend on the thread count).
  const SyntheticSamples small = MakeSyntheticSamples(5000, 3, 7), large = MakeSyntheticSamples(9000, 3, 7);
  for (int v = 0; v < 5000; ++v) {
    ASSERT_EQ(small.geometry.normal_world[v], large.geometry.normal_world[v]) << "vertex " << v;
    ASSERT_EQ(small.truth[v].Albedo(), large.truth[v].Albedo()) << "vertex " << v;
    for (int p = 0; p < 3; ++p) ASSERT_EQ(small.photos[p].rgb[v], large.photos[p].rgb[v]) << "vertex " << v;
  }
}

}  // namespace
}  // namespace glint
