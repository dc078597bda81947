#include "core/rti/image_fit.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "core/rti/normal_maps.h"
#include "core/util/error.h"
#include "tests/core/rti/rti_test_scene.h"

namespace glint {
namespace {

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

struct Errors {
  int well = 0, albedo_det = 0;
  double albedo_med = 0, ks_med = 0, shin_med = 0;
};

Errors Score(const ImageFit& fit, const PhongParams& truth) {
  Errors e;
  std::vector<double> a, ks, sh;
  for (const VertexModel& m : fit.model) {
    if (m.determined & kAlbedoDetermined) {
      ++e.albedo_det;
      a.push_back((m.params.Albedo() - truth.Albedo()).norm());
    }
    if (m.coverage != Coverage::kWellDetermined || !(m.determined & kShininessDetermined)) continue;
    ++e.well;
    ks.push_back(std::abs(m.params.ks - truth.ks) / truth.ks);
    sh.push_back(std::abs(m.params.shininess - truth.shininess) / truth.shininess);
  }
  if (!a.empty()) e.albedo_med = Median(a);
  if (!ks.empty()) e.ks_med = Median(ks), e.shin_med = Median(sh);
  return e;
}

testing::RtiSceneSpec ShinySpec() {
  testing::RtiSceneSpec spec;
  spec.num_lights = 32;
  spec.material = PhongParams::FromAlbedo(Eigen::Vector3d(0.5, 0.4, 0.3), 0.3, 30.0);
  spec.noise_sigma = 0.005;
  return spec;
}

TEST(ImageFit, RecoversNormalsAndPhongParametersOfAShinyRelief) {
  const testing::RtiSceneSpec spec = ShinySpec();
  const testing::RtiScene scene = testing::MakeRtiScene(spec);
  const RtiStack stack = StackFromPhotos(scene.photos, scene.lights, scene.mask, {});
  const ImageGrid grid = MakeImageGrid(stack.cell_mask);
  const ImageFit fit = FitImageSpace(stack, grid, {}, {});
  ASSERT_TRUE(fit.stereo.has_value());
  const AngularErrorStats ne = AngularError(fit.normals, NormalsFromImage(scene.truth_normals, grid, 1));
  EXPECT_LT(ne.median_deg, 1.5);
  const Errors e = Score(fit, spec.material);
  EXPECT_GT(e.albedo_det, 0.85 * grid.NumVertices());
  EXPECT_LT(e.albedo_med, 0.02);
  EXPECT_GT(e.well, 0.3 * grid.NumVertices());
  EXPECT_LT(e.ks_med, 0.15);
  EXPECT_LT(e.shin_med, 0.15);
}

TEST(ImageFit, GivenNormalsAreUsedAsTheyAre) {
  const testing::RtiSceneSpec spec = ShinySpec();
  const testing::RtiScene scene = testing::MakeRtiScene(spec);
  const RtiStack stack = StackFromPhotos(scene.photos, scene.lights, scene.mask, {});
  const ImageGrid grid = MakeImageGrid(stack.cell_mask);
  ImageFitInput input;
  input.normals = NormalsFromImage(scene.truth_normals, grid, 1);
  const ImageFit fit = FitImageSpace(stack, grid, input, {});
  EXPECT_FALSE(fit.stereo.has_value());
  for (int v = 0; v < grid.NumVertices(); ++v) EXPECT_NEAR((fit.normals[v] - input.normals[v]).norm(), 0, 1e-6);
  const Errors e = Score(fit, spec.material);
  EXPECT_LT(e.albedo_med, 0.02);
  EXPECT_LT(e.ks_med, 0.12);
  EXPECT_LT(e.shin_med, 0.12);
}

TEST(ImageFit, BlocksAverageThePhotos) {
  const testing::RtiSceneSpec spec = ShinySpec();
  const testing::RtiScene scene = testing::MakeRtiScene(spec);
  RtiStackOptions so;
  so.block = 2;
  const RtiStack stack = StackFromPhotos(scene.photos, scene.lights, scene.mask, so);
  EXPECT_EQ(stack.cols, spec.size / 2);
  const ImageGrid grid = MakeImageGrid(stack.cell_mask);
  const ImageFit fit = FitImageSpace(stack, grid, {}, {});
  const Errors e = Score(fit, spec.material);
  EXPECT_GT(e.albedo_det, 0.8 * grid.NumVertices());
  EXPECT_LT(e.albedo_med, 0.03);
}

TEST(ImageFit, StereoShadowsAreFlaggedShadowedAndHighlightsKept) {
  const testing::RtiScene scene = testing::MakeRtiScene(ShinySpec());
  const RtiStack stack = StackFromPhotos(scene.photos, scene.lights, scene.mask, {});
  const ImageGrid grid = MakeImageGrid(stack.cell_mask);
  const ImageFit fit = FitImageSpace(stack, grid, {}, {});
  long long shadows = 0, highlights_usable = 0;
  for (int k = 0; k < stack.NumPhotos(); ++k)
    for (int v = 0; v < grid.NumVertices(); ++v) {
      const StereoSample c = fit.stereo->sample[k][v];
      if (c == StereoSample::kShadow) {
        ++shadows;
        EXPECT_TRUE(fit.samples[k].flags[v] & kSampleShadowed);
      }
      if (c == StereoSample::kHighlight && !(fit.samples[k].flags[v] & kSampleUnusable)) ++highlights_usable;
    }
  EXPECT_GT(shadows, 0);
  EXPECT_GT(highlights_usable, 0);
}

TEST(ImageFit, MismatchedInputsAreInputErrors) {
  const testing::RtiScene scene = testing::MakeRtiScene({});
  const RtiStack stack = StackFromPhotos(scene.photos, scene.lights, scene.mask, {});
  const ImageGrid grid = MakeImageGrid(stack.cell_mask);
  ImageFitInput input;
  input.normals.assign(3, Eigen::Vector3d::UnitZ());
  EXPECT_THROW(FitImageSpace(stack, grid, input, {}), InputError);
}

}  // namespace
}  // namespace glint
