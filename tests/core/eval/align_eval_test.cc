#include "core/eval/align_eval.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "core/sim/builtin_meshes.h"

namespace glint {
namespace {

TEST(MakeAlignCase, ClicksNoiseAndPerturbationAsAsked) {
  const Mesh mesh = MakeBumpySphere(4, 1.0, 0.05, 4);
  AlignCaseOptions o;
  o.width = 160;
  o.height = 120;
  o.clicks = 8;
  o.click_noise_px = 3;
  o.held_out = 100;
  o.seed = 3;
  const AlignCase c = MakeAlignCase(mesh, o);
  ASSERT_EQ(c.pairs.size(), 8u);
  EXPECT_EQ(c.held_out_vertices.size(), 100u);
  double ss = 0;
  for (const auto& p : c.pairs) {
    ASSERT_GE(p.vertex, 0);
    EXPECT_TRUE(c.truth.InImage(p.pixel));
    ss += (p.pixel - *c.truth.ImgFromCam(c.truth.CamFromWorld(mesh.positions[p.vertex].cast<double>()))).squaredNorm();
    for (int h : c.held_out_vertices) EXPECT_NE(h, p.vertex);
  }
  const double rms = std::sqrt(ss / 8);
  EXPECT_GT(rms, 1.5);
  EXPECT_LT(rms, 8.0);
  const CameraErrors e = CompareCameras(c.initial, c.truth, mesh, c.held_out_vertices);
  EXPECT_GE(e.rotation_deg, 5 - 1e-9);
  EXPECT_LE(e.rotation_deg, 10 + 1e-9);
  EXPECT_GE(e.focal_pct, 5 - 1e-9);
  EXPECT_LE(e.focal_pct, 10 + 1e-9);
  EXPECT_GT(e.held_out_px, 3.0);
  // The photo is shaded: not flat, and dark off the object.
  double lo, hi;
  cv::Mat grey;
  cv::cvtColor(c.photo.rgb, grey, cv::COLOR_RGB2GRAY);
  cv::minMaxLoc(grey, &lo, &hi);
  EXPECT_LT(lo, 0.05);
  EXPECT_GT(hi, 0.4);
}

TEST(CompareCameras, ZeroForTheSameCamera) {
  const Mesh mesh = MakeIcosphere(2, 1.0);
  const Camera c = LookAtCamera({0, 0, 5}, {0, 0, 0}, {0, 1, 0}, 100, 80, 40);
  const CameraErrors e = CompareCameras(c, c, mesh, {0, 1, 2});
  EXPECT_NEAR(e.rotation_deg, 0, 1e-6);
  EXPECT_NEAR(e.center_pct, 0, 1e-9);
  EXPECT_NEAR(e.focal_pct, 0, 1e-12);
  EXPECT_NEAR(e.held_out_px, 0, 1e-9);
}

}  // namespace
}  // namespace glint
