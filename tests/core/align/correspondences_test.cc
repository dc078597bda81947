#include "core/align/correspondences.h"

#include <gtest/gtest.h>

#include <random>

#include "core/util/error.h"

namespace glint {
namespace {

// A camera at 4 units looking at a cloud of points around the origin.
struct PairsSetup {
  Camera truth;
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> pixels;
};

PairsSetup MakeSetup(int n, double noise_px, uint64_t seed) {
  PairsSetup s;
  s.truth = LookAtCamera({1.2, 0.8, 4.0}, {0, 0, 0}, {0, 1, 0}, 400, 300, 40);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-0.8, 0.8);
  std::normal_distribution<double> g(0, 1);
  while (static_cast<int>(s.points.size()) < n) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    const Eigen::Vector2d px = *s.truth.ImgFromCam(s.truth.CamFromWorld(p)) + noise_px * Eigen::Vector2d(g(rng), g(rng));
    if (!s.truth.InImage(px)) continue;
    s.points.push_back(p);
    s.pixels.push_back(px);
  }
  return s;
}

TEST(InitialisePose, RecoversPoseAndFocalFromExactPairs) {
  const PairsSetup s = MakeSetup(8, 0.0, 1);
  const PoseInit r = InitialisePose(s.points, s.pixels, 400, 300, std::nullopt);
  EXPECT_TRUE(r.focal_estimated);
  EXPECT_NEAR(r.camera.fx / s.truth.fx, 1.0, 1e-4);
  EXPECT_NEAR(r.camera.cx, 199.5, 1e-12);  // the image centre
  EXPECT_LT((r.camera.CenterWorld() - s.truth.CenterWorld()).norm(), 1e-3);
  EXPECT_LT(r.rms_px, 1e-3);
  for (const auto& p : r.pairs) EXPECT_FALSE(p.outlier);
}

TEST(InitialisePose, NoisyClicksGiveResidualsNearTheNoise) {
  const PairsSetup s = MakeSetup(10, 2.0, 2);
  const PoseInit r = InitialisePose(s.points, s.pixels, 400, 300, std::nullopt);
  EXPECT_GT(r.rms_px, 0.5);
  EXPECT_LT(r.rms_px, 4.0);
  // Least squares: the fitted camera explains the clicks at least as well as the truth.
  EXPECT_LE(r.rms_px, RmsResidual(ReprojectionResiduals(s.truth, s.points, s.pixels)) + 1e-6);
}

TEST(InitialisePose, FlagsAWrongClickAndRefitsWithoutIt) {
  PairsSetup s = MakeSetup(9, 0.5, 3);
  s.pixels[4] += Eigen::Vector2d(30, -22);
  const PoseInit r = InitialisePose(s.points, s.pixels, 400, 300, std::nullopt);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(r.pairs[i].outlier, i == 4) << "pair " << i;
  EXPECT_EQ(r.pairs_used, 8);
  EXPECT_GT(r.pairs[4].loo_residual_px, 25);
  EXPECT_GT(r.pairs[4].residual_px, 25);  // the refit does not bend towards it
  EXPECT_LT(r.rms_px, 1.5);
  EXPECT_NEAR(r.camera.fx / s.truth.fx, 1.0, 0.03);
}

TEST(InitialisePose, FourPairsWithAKnownFocal) {
  const PairsSetup s = MakeSetup(4, 0.0, 4);
  Camera initial = s.truth;
  initial.cam_from_world.setIdentity();
  const PoseInit r = InitialisePose(s.points, s.pixels, 400, 300, initial);
  EXPECT_FALSE(r.focal_estimated);
  EXPECT_DOUBLE_EQ(r.camera.fx, s.truth.fx);
  EXPECT_LT((r.camera.CenterWorld() - s.truth.CenterWorld()).norm(), 1e-3);
}

TEST(InitialisePose, TooFewPairsIsAClearError) {
  const PairsSetup s = MakeSetup(5, 0.0, 5);
  try {
    InitialisePose(s.points, s.pixels, 400, 300, std::nullopt);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("too few pairs: 5 given, 6 needed"), std::string::npos) << e.what();
  }
  const PairsSetup s3 = MakeSetup(3, 0.0, 5);
  EXPECT_THROW(InitialisePose(s3.points, s3.pixels, 400, 300, s.truth), InputError);
}

TEST(InitialisePose, CollinearPairsAreAClearError) {
  PairsSetup s = MakeSetup(7, 0.0, 6);
  for (int i = 0; i < 7; ++i) {
    s.points[i] = Eigen::Vector3d(-0.5, 0.2, 0.1) + i * Eigen::Vector3d(0.15, 0.05, -0.02);
    s.pixels[i] = *s.truth.ImgFromCam(s.truth.CamFromWorld(s.points[i]));
  }
  try {
    InitialisePose(s.points, s.pixels, 400, 300, std::nullopt);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("collinear"), std::string::npos) << e.what();
  }
}

TEST(InitialisePose, APixelOutsideTheImageIsAClearError) {
  PairsSetup s = MakeSetup(7, 0.0, 7);
  s.pixels[3] = Eigen::Vector2d(410, 20);
  try {
    InitialisePose(s.points, s.pixels, 400, 300, std::nullopt);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("pair 3: pixel (410, 20) is outside the 400x300 photo"), std::string::npos)
        << e.what();
  }
  s.pixels[3] = Eigen::Vector2d(NAN, 20);
  EXPECT_THROW(InitialisePose(s.points, s.pixels, 400, 300, std::nullopt), InputError);
}

TEST(InitialisePose, RepeatedPointsAndAWrongSizedCameraAreErrors) {
  PairsSetup s = MakeSetup(7, 0.0, 8);
  s.points[2] = s.points[5];
  EXPECT_THROW(InitialisePose(s.points, s.pixels, 400, 300, std::nullopt), InputError);
  const PairsSetup t = MakeSetup(7, 0.0, 8);
  Camera wrong = t.truth;
  wrong.width = 640;
  EXPECT_THROW(InitialisePose(t.points, t.pixels, 400, 300, wrong), InputError);
}

TEST(ResolvePairPoints, VertexOutOfRangeIsAClearError) {
  Mesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  std::vector<ClickedPair> pairs(2);
  pairs[0].vertex = 1;
  pairs[1].vertex = 3;
  try {
    ResolvePairPoints(m, pairs);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("pair 1: vertex 3 is out of range (the mesh has 3 vertices)"), std::string::npos)
        << e.what();
  }
  pairs[1].vertex = -1;
  pairs[1].point_world = Eigen::Vector3d(2, 3, 4);
  const auto pts = ResolvePairPoints(m, pairs);
  EXPECT_EQ(pts[0], Eigen::Vector3d(1, 0, 0));
  EXPECT_EQ(pts[1], Eigen::Vector3d(2, 3, 4));
}

TEST(ReprojectionResiduals, InfiniteBehindTheCamera) {
  const Camera c = LookAtCamera({0, 0, 4}, {0, 0, 0}, {0, 1, 0}, 100, 100, 40);
  const auto r = ReprojectionResiduals(c, {{0, 0, 0}, {0, 0, 8}}, {{49.5, 49.5}, {0, 0}});
  EXPECT_NEAR(r[0], 0, 1e-9);
  EXPECT_TRUE(std::isinf(r[1]));
  EXPECT_TRUE(std::isinf(RmsResidual(r)));
  EXPECT_NEAR(RmsResidual(r, {1, 0}), 0, 1e-9);
}

}  // namespace
}  // namespace glint
