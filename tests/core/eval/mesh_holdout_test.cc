// Tests of core/eval/mesh_holdout.h: a sphere of one material rendered under 36 lights
// with a little noise; the truth model relights the held-out photos at high PSNR, wrong
// models score measurably lower, held-out photos never reach the fit, bad options are
// InputErrors.
#include "core/eval/mesh_holdout.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "core/fit/vertex_model.h"
#include "core/render/renderer.h"
#include "core/util/error.h"
#include "tests/core/fit/rendered_capture.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

using glint::testing::InputErrorOf;

const PhongParams kTruth = PhongParams::FromAlbedo({0.6, 0.4, 0.2}, 0.4, 40.0);
constexpr double kNoise = 0.003;  // linear; PSNR of the truth about 20 log10(1 / 0.003) = 50 dB

const glint::testing::RenderedCapture& Capture() {
  static const glint::testing::RenderedCapture capture = [] {
    glint::testing::RenderedCapture c = glint::testing::RenderSphereCapture(kTruth, 36, 65.0);
    cv::RNG rng(7);
    for (Photo& p : c.photos) {
      cv::Mat noise(p.rgb.size(), CV_32FC3);
      rng.fill(noise, cv::RNG::NORMAL, 0.0, kNoise);
      p.rgb = p.rgb + noise;  // (a little below 0 on the background: it is not scored)
    }
    return c;
  }();
  return capture;
}

MeshHoldoutOptions Options() {
  MeshHoldoutOptions o;
  o.models = {ReflectanceModel::kPerVertex};
  o.fitter.sampler.cast_shadows = false;  // rendered without (a convex sphere casts none)
  o.fitter.sampler.shadow.resolution = 256;
  return o;
}

RenderOptions NoShadows() {
  RenderOptions ro;
  ro.cast_shadows = false;
  return ro;
}

RelightScore Score(const std::vector<PhongParams>& params, int k) {
  const auto& c = Capture();
  const cv::Mat mask = ScoredPixels(RenderCameraGBuffer(c.mesh, c.camera), c.photos[k], "photo");
  return ScoreRelighting(c.mesh, c.camera, params, c.lights[k], c.photos[k], mask, NoShadows());
}

TEST(MeshHoldout, TruthScoresHighAndWrongModelsScoreLower) {
  const auto& c = Capture();
  const std::vector<PhongParams> truth(c.mesh.NumVertices(), kTruth);
  std::vector<PhongParams> halved = truth;
  for (PhongParams& p : halved) p.kd *= 0.5;
  // The rim (normal more than 60 degrees from the view direction) left without a model.
  std::vector<PhongParams> black_rim = truth;
  int rim = 0;
  for (int v = 0; v < c.mesh.NumVertices(); ++v) {
    const Eigen::Vector3d n = c.mesh.normals[v].cast<double>();
    const Eigen::Vector3d e = c.camera.ViewDirWorld(c.mesh.positions[v].cast<double>());
    if (n.dot(e) < 0.5) {
      black_rim[v] = UndeterminedVertex().params;
      ++rim;
    }
  }
  ASSERT_GT(rim, 0);
  for (int k : {0, 9, 20}) {
    const RelightScore t = Score(truth, k), h = Score(halved, k), b = Score(black_rim, k);
    EXPECT_GT(t.psnr_linear, 40) << "photo " << k;
    EXPECT_NEAR(t.rmse_linear, kNoise, 0.3 * kNoise) << "photo " << k << ": the truth's error is the noise";
    EXPECT_GT(t.psnr_srgb, 25) << "photo " << k;
    EXPECT_LT(h.psnr_linear, t.psnr_linear - 10) << "photo " << k;
    EXPECT_LT(h.psnr_srgb, t.psnr_srgb - 5) << "photo " << k;
    EXPECT_LT(b.psnr_linear, t.psnr_linear - 5) << "photo " << k;
    EXPECT_LT(b.psnr_srgb, t.psnr_srgb - 5) << "photo " << k;
  }
}

TEST(MeshHoldout, ScoredPixelsAreTheSilhouetteLessUnusablePixels) {
  const auto& c = Capture();
  const GBuffer g = RenderCameraGBuffer(c.mesh, c.camera);
  Photo photo = c.photos[3];
  const int covered = static_cast<int>(std::count_if(g.face.begin(), g.face.end(), [](int f) { return f >= 0; }));
  EXPECT_EQ(cv::countNonZero(ScoredPixels(g, photo, "p")), covered);
  photo.unusable.at<uint8_t>(32, 32) = kPixelSaturated;
  photo.rgb.at<cv::Vec3f>(31, 32)[1] = NAN;
  ASSERT_TRUE(g.Covered(32, 32) && g.Covered(32, 31));
  EXPECT_EQ(cv::countNonZero(ScoredPixels(g, photo, "p")), covered - 2);
  Photo small = photo;
  small.rgb = photo.rgb(cv::Rect(0, 0, 32, 32)).clone();
  small.unusable = photo.unusable(cv::Rect(0, 0, 32, 32)).clone();
  EXPECT_NE(InputErrorOf([&] { ScoredPixels(g, small, "small.png"); }).find("small.png: the photo is 32 x 32"),
            std::string::npos);
}

TEST(MeshHoldout, FitsOnTheTrainingPhotosOnlyAndScoresTheHeldOut) {
  const auto& c = Capture();
  std::set<int> corrupt;
  std::vector<int> loads(c.photos.size(), 0);
  auto load = [&](int k) {
    ++loads[k];
    Photo p = c.photos[k];
    if (corrupt.count(k)) p.rgb.setTo(cv::Scalar::all(0.5));
    return p;
  };
  MeshHoldoutOptions o = Options();
  o.curve = {9, 27};
  const MeshHoldoutResult clean = EvaluateMeshHoldout(c.mesh, c.camera, c.lights, load, o);
  ASSERT_EQ(clean.split.held_out, (std::vector<int>{0, 4, 8, 12, 16, 20, 24, 28, 32}));
  EXPECT_EQ(clean.split.training.size(), 27u);
  EXPECT_EQ(clean.fitted_photos, 27) << "the fit saw the training photos only";
  for (int n : loads) EXPECT_EQ(n, 1) << "every photo is loaded once";
  ASSERT_EQ(clean.rows.size(), 9u);
  ASSERT_EQ(clean.mean.size(), 1u);
  EXPECT_GT(clean.visible_vertices, 0);
  EXPECT_GT(clean.albedo_determined[0], clean.visible_vertices / 2);
  for (const MeshHoldoutRow& r : clean.rows) {
    EXPECT_GT(r.pixels, 1000);
    EXPECT_EQ(r.pixels, r.covered);
    ASSERT_EQ(r.score.size(), 1u);
    // The fitted model relights the held-out lights, less well than the truth: the rim
    // (past the grazing-view limit, never fitted) renders black and per-vertex lobes
    // miss highlights their vertex never saw (measured 24.5 to 27.6 dB; the truth 50).
    EXPECT_GT(r.score[0].psnr_linear, 20) << "photo " << r.photo;
    EXPECT_LT(r.score[0].psnr_linear, Score(std::vector<PhongParams>(c.mesh.NumVertices(), kTruth), r.photo).psnr_linear + 1)
        << "photo " << r.photo;
  }
  ASSERT_EQ(clean.curve.size(), 2u);
  EXPECT_EQ(clean.curve[0].photos, 9);
  EXPECT_EQ(clean.curve[1].photos, 27);
  EXPECT_DOUBLE_EQ(clean.curve[1].mean[0].psnr_srgb, clean.mean[0].psnr_srgb) << "the full fit is the curve's last point";
  EXPECT_LT(clean.curve[0].mean[0].psnr_srgb, clean.curve[1].mean[0].psnr_srgb) << "more photos, better relighting";

  // A held-out photo spoilt: its own row falls, every other row is the same bit for bit
  // (it never reached the fit).
  corrupt = {4};
  const MeshHoldoutResult spoilt_test = EvaluateMeshHoldout(c.mesh, c.camera, c.lights, load, o);
  for (std::size_t i = 0; i < clean.rows.size(); ++i) {
    if (clean.rows[i].photo == 4) {
      EXPECT_LT(spoilt_test.rows[i].score[0].psnr_linear, clean.rows[i].score[0].psnr_linear - 10);
    } else {
      EXPECT_EQ(spoilt_test.rows[i].score[0].rmse_linear, clean.rows[i].score[0].rmse_linear) << "photo " << clean.rows[i].photo;
    }
  }
  // A training photo spoilt changes the fit, and so the held-out scores.
  corrupt = {5};
  const MeshHoldoutResult spoilt_train = EvaluateMeshHoldout(c.mesh, c.camera, c.lights, load, o);
  EXPECT_NE(spoilt_train.rows[0].score[0].rmse_linear, clean.rows[0].score[0].rmse_linear);

  const std::string table = FormatMeshHoldoutTable(clean);
  EXPECT_NE(table.find("per-vertex RMSE lin | per-vertex PSNR lin dB | per-vertex RMSE sRGB | per-vertex PSNR sRGB dB"),
            std::string::npos)
      << table;
  EXPECT_NE(table.find("\n| 32 | "), std::string::npos) << table;
  EXPECT_NE(table.find("\n| mean of 9 |"), std::string::npos) << table;
  const std::string curve = FormatMeshHoldoutCurve(clean);
  EXPECT_NE(curve.find("\n| 9 | "), std::string::npos) << curve;
  EXPECT_NE(curve.find("\n| 27 | "), std::string::npos) << curve;
}

TEST(MeshHoldout, OnePhotoHeldOutAndBothModelsSideBySide) {
  const auto& c = Capture();
  MeshHoldoutOptions o = Options();
  o.holdout = 7;
  o.models = {ReflectanceModel::kShared, ReflectanceModel::kPerVertex};
  const MeshHoldoutResult r =
      EvaluateMeshHoldout(c.mesh, c.camera, c.lights, [&](int k) { return c.photos[k]; }, o);
  ASSERT_EQ(r.rows.size(), 1u);
  EXPECT_EQ(r.rows[0].photo, 7);
  EXPECT_EQ(r.fitted_photos, 35);
  ASSERT_EQ(r.rows[0].score.size(), 2u);
  for (const RelightScore& s : r.rows[0].score) {
    EXPECT_TRUE(std::isfinite(s.psnr_linear));
    EXPECT_GT(s.psnr_linear, 25);
  }
  const std::string table = FormatMeshHoldoutTable(r);
  EXPECT_LT(table.find("shared RMSE lin"), table.find("per-vertex RMSE lin")) << table;
}

TEST(MeshHoldout, BadOptionsAreInputErrors) {
  const auto& c = Capture();
  auto split = [&](const MeshHoldoutOptions& o, int n) { return InputErrorOf([&] { SplitHoldout(o, n); }); };
  MeshHoldoutOptions o = Options();
  o.stride = 0;
  EXPECT_NE(split(o, 36).find("--stride must be >= 1"), std::string::npos);
  o.stride = 1;
  EXPECT_NE(split(o, 36).find("leaves no photo to fit"), std::string::npos);
  o = Options();
  o.holdout = 36;
  EXPECT_NE(split(o, 36).find("--holdout 36 is not a photo index (0..35)"), std::string::npos);
  o = Options();
  o.holdout = 0;
  EXPECT_NE(split(o, 1).find("leaves no photo to fit"), std::string::npos);
  o = Options();
  o.curve = {8, 40};
  EXPECT_NE(split(o, 36).find("--curve 40: only 27 training photos"), std::string::npos);
  o.curve = {8, 8};
  EXPECT_NE(split(o, 36).find("ascending"), std::string::npos);
  o = Options();
  o.models = {ReflectanceModel::kPerVertex, ReflectanceModel::kPerVertex};
  EXPECT_NE(split(o, 36).find("per-vertex given twice"), std::string::npos);
  o.models.clear();
  EXPECT_NE(split(o, 36).find("no model"), std::string::npos);
  o = Options();
  o.backend = Backend::kGl;
  EXPECT_NE(split(o, 36).find("cpu or cpu-simd"), std::string::npos);
  // Nothing is loaded before the options are checked.
  o = Options();
  o.stride = 1;
  int loads = 0;
  EXPECT_FALSE(InputErrorOf([&] {
                 EvaluateMeshHoldout(c.mesh, c.camera, c.lights, [&](int k) { ++loads; return c.photos[k]; }, o);
               }).empty());
  EXPECT_EQ(loads, 0);
}

}  // namespace
}  // namespace glint
