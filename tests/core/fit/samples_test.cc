// Tests of core/fit/samples.h: gathering one vertex's samples over the photos.
#include "core/fit/samples.h"

#include <gtest/gtest.h>

#include "core/model/phong.h"
#include "tests/core/fit/synthetic_samples.h"

namespace glint {
namespace {

TEST(GatherVertexSamples, AngleTermsFlagsAndOrder) {
  VertexGeometry geom;
  const Eigen::Vector3d n0 = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d n1 = Eigen::Vector3d(1, 0, 1).normalized();
  const Eigen::Vector3d e = glint::testing::AroundAxis(n0, 20, 90);
  geom.normal_world = {n0, n1};
  geom.view_dir_world = {e, e};
  geom.pixel = {{1, 2}, {3, 4}};
  geom.visible = {1, 1};
  std::vector<PhotoSamples> photos(3);
  const Eigen::Vector3d dirs[3] = {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0.6, 0, 0.8),
                                   Eigen::Vector3d(-1, 0, 0.1).normalized()};
  for (int p = 0; p < 3; ++p) {
    photos[p].name = "photo" + std::to_string(p);
    photos[p].light_dir_world = dirs[p];
    photos[p].light_rgb = Eigen::Vector3d(1, 2, 3) * (p + 1);
    photos[p].rgb = {Eigen::Vector3f(0.1f * p, 0.2f, 0.3f), Eigen::Vector3f(0.5f, 0.5f * p, 0.5f)};
    photos[p].flags = {static_cast<uint8_t>(p == 1 ? kSampleShadowed : 0), static_cast<uint8_t>(1 << p)};
  }
  std::vector<VertexSample> out(5);  // stale contents are replaced
  GatherVertexSamples(geom, photos, 1, &out);
  ASSERT_EQ(out.size(), 3u);
  for (int p = 0; p < 3; ++p) {
    EXPECT_EQ(out[p].photo, p);
    EXPECT_NEAR(out[p].n_dot_l, n1.dot(dirs[p]), 1e-15);
    EXPECT_NEAR(out[p].r_dot_e, Reflect(dirs[p], n1).dot(e), 1e-15);
    EXPECT_EQ(out[p].flags, 1 << p);
    EXPECT_EQ(out[p].light, photos[p].light_rgb);
    EXPECT_LT((out[p].rgb - photos[p].rgb[1].cast<double>()).norm(), 1e-7);
  }
  GatherVertexSamples(geom, photos, 0, &out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[1].flags, kSampleShadowed);
  EXPECT_NEAR(out[0].n_dot_l, 1.0, 1e-15);
  EXPECT_NEAR(out[0].r_dot_e, n0.dot(e), 1e-15) << "light along the normal: R = N";
  GatherVertexSamples(geom, {}, 0, &out);
  EXPECT_TRUE(out.empty());
}

}  // namespace
}  // namespace glint
