#include "core/rti/ptm.h"

#include <gtest/gtest.h>

#include "core/rti/holdout.h"
#include "core/util/error.h"
#include "tests/core/rti/rti_test_scene.h"

namespace glint {
namespace {

TEST(Ptm, ReproducesABiquadraticExactly) {
  // Photos whose every pixel is a known biquadratic in (lu, lv).
  testing::RtiSceneSpec spec;
  spec.num_lights = 16;
  testing::RtiScene scene = testing::MakeRtiScene(spec);
  for (std::size_t k = 0; k < scene.photos.size(); ++k) {
    const Eigen::Vector3d l = scene.lights[k].dir_rti;
    const float value = static_cast<float>(0.2 + 0.1 * l.x() - 0.05 * l.y() + 0.3 * l.x() * l.x() + 0.1 * l.x() * l.y());
    scene.photos[k].rgb.setTo(cv::Scalar::all(value));
    scene.photos[k].unusable.setTo(0);
  }
  const RtiStack stack = StackFromPhotos(scene.photos, scene.lights, scene.mask, {});
  const ImageGrid grid = MakeImageGrid(stack.cell_mask);
  const PtmModel ptm = FitPtm(stack, grid);
  const Eigen::Vector3d l = Eigen::Vector3d(0.3, -0.2, 0.9).normalized();
  const double want = 0.2 + 0.1 * l.x() - 0.05 * l.y() + 0.3 * l.x() * l.x() + 0.1 * l.x() * l.y();
  for (int v = 0; v < grid.NumVertices(); v += 37) EXPECT_NEAR(EvaluatePtm(ptm, v, l).x(), want, 1e-5);
}

TEST(Ptm, NearlyReproducesAHeldOutLambertianPhoto) {
  testing::RtiSceneSpec spec;
  spec.cast_shadows = false;
  spec.relief_scale = 0.3;  // gentle slopes: no attached shadows under these lights
  spec.num_lights = 24;
  const testing::RtiScene scene = testing::MakeRtiScene(spec);
  const RtiStack all = StackFromPhotos(scene.photos, scene.lights, scene.mask, {});
  const ImageGrid grid = MakeImageGrid(all.cell_mask);
  std::vector<int> vertices(grid.NumVertices());
  for (int v = 0; v < grid.NumVertices(); ++v) vertices[v] = v;
  for (int k : {0, 7, 15}) {
    const PtmModel ptm = FitPtm(all.WithoutPhoto(k), grid);
    double rmse = 0, psnr = 0;
    DisplayError(all, grid, k, vertices, [&](int v) { return EvaluatePtm(ptm, v, all.lights[k].dir_rti); }, &rmse,
                 &psnr);
    // Measured 35.4 dB for photo 0 (the highest light, at the edge of the others in (lu, lv)),
    // above 40 dB for the others: the biquadratic approximates sqrt(1 - lu^2 - lv^2).
    EXPECT_GT(psnr, k == 0 ? 34.0 : 40.0) << "photo " << k;
  }
}

TEST(Ptm, TooFewOrDegenerateLightsAreInputErrors) {
  testing::RtiSceneSpec spec;
  spec.num_lights = 5;
  testing::RtiScene scene = testing::MakeRtiScene(spec);
  RtiStack stack = StackFromPhotos(scene.photos, scene.lights, scene.mask, {});
  const ImageGrid grid = MakeImageGrid(stack.cell_mask);
  EXPECT_THROW(FitPtm(stack, grid), InputError);
  // Eight photos all under the same light: the biquadratic is not determined.
  spec.num_lights = 8;
  scene = testing::MakeRtiScene(spec);
  for (auto& l : scene.lights) l.dir_rti = Eigen::Vector3d(0.2, 0.1, 1).normalized();
  stack = StackFromPhotos(scene.photos, scene.lights, scene.mask, {});
  EXPECT_THROW(FitPtm(stack, grid), InputError);
}

}  // namespace
}  // namespace glint
