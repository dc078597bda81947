#include "core/align/align_render.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/sim/builtin_meshes.h"

namespace glint {
namespace {

TEST(CpuAlignRenderer, SphereCoverageAndNormals) {
  const Mesh sphere = MakeIcosphere(4, 1.0);
  const std::vector<float> ao(sphere.NumVertices(), 1.0f);
  auto r = MakeCpuAlignRenderer(sphere, ao);
  EXPECT_EQ(r->Name(), "cpu");
  const Camera cam = LookAtCamera({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 80, 60, 40);
  const AlignRender img = r->Render(cam, 2);
  ASSERT_EQ(img.width, 160);
  ASSERT_EQ(img.height, 120);
  // Silhouette of a unit sphere at distance 5: radius f * tan(asin(1/5)) render pixels.
  const double f2 = SupersampledCamera(cam, 2).fx;
  const double rad = f2 * std::tan(std::asin(0.2));
  EXPECT_NEAR(img.CoveredCount(), M_PI * rad * rad, 0.04 * M_PI * rad * rad);
  // The centre faces the camera (camera z forward: normal z = -1).
  const Eigen::Vector3f n = img.normal_cam[60 * 160 + 80];
  EXPECT_NEAR(n.z(), -1.0f, 0.02f);
  // Right of the centre the normal points right (+x in the camera frame).
  EXPECT_GT(img.normal_cam[60 * 160 + 80 + static_cast<int>(0.7 * rad)].x(), 0.5f);
  EXPECT_EQ(img.covered[0], 0);
  EXPECT_EQ(img.normal_cam[0], Eigen::Vector3f::Zero());
}

TEST(ResizedCamera, PixelEdgesMapToPixelEdges) {
  const Camera cam = LookAtCamera({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 80, 60, 40);
  const Camera half = ResizedCamera(cam, 40, 30);
  const Eigen::Vector3d p(0.3, -0.2, 0.1);
  const Eigen::Vector2d a = *cam.ImgFromCam(cam.CamFromWorld(p));
  const Eigen::Vector2d b = *half.ImgFromCam(half.CamFromWorld(p));
  EXPECT_NEAR((b.x() + 0.5) * 2, a.x() + 0.5, 1e-9);
  EXPECT_NEAR((b.y() + 0.5) * 2, a.y() + 0.5, 1e-9);
}

TEST(VertexAmbientOcclusion, OpenOnASphereLowerInADent) {
  const Mesh sphere = MakeIcosphere(2, 1.0);
  const auto ao = VertexAmbientOcclusion(sphere, {16, 128});
  for (float v : ao) EXPECT_GT(v, 0.85f);
  const Mesh relief = MakeConcaveRelief(41, 1.0);
  const auto rao = VertexAmbientOcclusion(relief, {32, 256});
  double lo = 1, hi = 0;
  for (float v : rao) {
    lo = std::min(lo, static_cast<double>(v));
    hi = std::max(hi, static_cast<double>(v));
  }
  EXPECT_GT(hi, 0.95);
  EXPECT_LT(lo, 0.7);  // the dent and the foot of the ridge are enclosed
}

TEST(AmbientOcclusionOptions, CheckRejectsBadValues) {
  AmbientOcclusionOptions o;
  o.directions = 0;
  EXPECT_ANY_THROW(o.Check());
}

}  // namespace
}  // namespace glint
