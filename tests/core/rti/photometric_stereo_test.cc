#include "core/rti/photometric_stereo.h"

#include <gtest/gtest.h>

#include "core/rti/normal_maps.h"
#include "core/util/error.h"
#include "tests/core/rti/rti_test_scene.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

struct StereoRun {
  RtiStack stack;
  ImageGrid grid;
  PhotometricStereoResult ps;
  std::vector<Eigen::Vector3d> truth;
};

StereoRun RunOn(const testing::RtiScene& scene, const PhotometricStereoOptions& options = {}) {
  StereoRun r;
  r.stack = StackFromPhotos(scene.photos, scene.lights, scene.mask, {});
  r.grid = MakeImageGrid(r.stack.cell_mask);
  r.ps = RunPhotometricStereo(r.stack, r.grid, options);
  r.truth = NormalsFromImage(scene.truth_normals, r.grid, 1);
  return r;
}

TEST(PhotometricStereo, ExactOnALambertianReliefWithoutShadows) {
  testing::RtiSceneSpec spec;
  spec.cast_shadows = false;
  const StereoRun r = RunOn(testing::MakeRtiScene(spec));
  const AngularErrorStats e = AngularError(r.ps.normal, r.truth);
  // Every vertex facing the camera within 60 deg gets a normal; where shading is
  // exactly Lambertian the solution is exact up to interpolation at the pixel centre.
  EXPECT_GT(e.count, 0.9 * r.grid.NumVertices());
  EXPECT_LT(e.median_deg, 0.5);
  EXPECT_LT(e.mean_deg, 3.0);
}

TEST(PhotometricStereo, RejectsCastShadowsAndHighlights) {
  testing::RtiSceneSpec spec;
  spec.material = PhongParams::FromAlbedo(Eigen::Vector3d(0.5, 0.4, 0.3), 0.4, 40.0);
  spec.noise_sigma = 0.005;
  const testing::RtiScene scene = testing::MakeRtiScene(spec);
  const StereoRun robust = RunOn(scene);
  const AngularErrorStats e = AngularError(robust.ps.normal, robust.truth);
  // Plain least squares over every sample for comparison (no rejection).
  PhotometricStereoOptions plain;
  plain.dark_fraction = 0;
  plain.dark_floor = 0;
  plain.tukey_c = 1e9;
  plain.max_iterations = 1;
  const StereoRun naive = RunOn(scene, plain);
  const AngularErrorStats en = AngularError(naive.ps.normal, naive.truth);
  EXPECT_LT(e.median_deg, 1.5);
  EXPECT_LT(e.mean_deg, 4.0);
  EXPECT_LT(e.mean_deg, 0.6 * en.mean_deg) << "least squares without rejection: mean " << en.mean_deg;
  // Outliers were found in both directions.
  long long shadow = 0, highlight = 0;
  for (const auto& photo : robust.ps.sample)
    for (StereoSample c : photo) shadow += c == StereoSample::kShadow, highlight += c == StereoSample::kHighlight;
  EXPECT_GT(shadow, 0);
  EXPECT_GT(highlight, 0);
}

TEST(PhotometricStereo, SaturatedSamplesAreNeverUsed) {
  testing::RtiSceneSpec spec;
  spec.cast_shadows = false;
  testing::RtiScene scene = testing::MakeRtiScene(spec);
  // Mark one pixel saturated in every photo but two: too few samples are left.
  const int x = spec.size / 2 + 10, y = spec.size / 2;
  for (std::size_t k = 2; k < scene.photos.size(); ++k) scene.photos[k].unusable.at<uint8_t>(y, x) = kPixelSaturated;
  const StereoRun r = RunOn(scene);
  const int v = r.grid.vertex_of_cell[y * r.grid.cols + x];
  ASSERT_GE(v, 0);
  EXPECT_EQ(r.ps.normal[v].norm(), 0.0);
  EXPECT_EQ(r.ps.sample[5][v], StereoSample::kUnusable);
}

TEST(PhotometricStereo, FewerThanThreePhotosIsAnInputError) {
  testing::RtiSceneSpec spec;
  spec.num_lights = 2;
  const testing::RtiScene scene = testing::MakeRtiScene(spec);
  const RtiStack stack = StackFromPhotos(scene.photos, scene.lights, scene.mask, {});
  EXPECT_THROW(RunPhotometricStereo(stack, MakeImageGrid(stack.cell_mask), {}), InputError);
}

// Real data: the UW Buddha (12 lights) against the course's reference normals.
TEST(PhotometricStereo, UwBuddhaAgainstReferenceNormals) {
  GLINT_SHARED_FILE_OR_SKIP(lights, "photometric/uw/lights.txt");
  GLINT_SHARED_FILE_OR_SKIP(ref_path, "photometric/uw/buddha/buddha.normals.dat");
  GLINT_SHARED_FILE_OR_SKIP(mask_path, "photometric/uw/buddha/buddha.mask.png");
  const std::vector<LightSpec> l = ReadLightListWithPattern(lights, "buddha/buddha.{K}.png");
  RtiStackOptions so;
  so.block = 2;  // fast: 256 x 170 cells
  so.photo.encoding = PhotoEncoding::kLinear;  // the UW photos are linear (8-bit copies of radiometric TGAs)
  const RtiStack stack = LoadRtiStack(l, ReadMaskImage(mask_path, 512, 340), so);
  const ImageGrid grid = MakeImageGrid(stack.cell_mask);
  const PhotometricStereoResult ps = RunPhotometricStereo(stack, grid, {});
  const AngularErrorStats e = AngularError(ps.normal, NormalsFromImage(ReadUwNormalsDat(ref_path), grid, 2));
  EXPECT_GT(e.count, 0.95 * grid.NumVertices());
  EXPECT_LT(e.median_deg, 2.0);  // measured 1.65
  EXPECT_LT(e.mean_deg, 4.0);  // measured 3.4
}

}  // namespace
}  // namespace glint
