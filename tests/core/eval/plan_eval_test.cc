#include "core/eval/plan_eval.h"

#include <gtest/gtest.h>

#include "core/util/error.h"

namespace glint {
namespace {

Scene Tiny() {
  Scene s;
  s.seed = 9;
  s.mesh.subdivisions = 3;
  s.material.kind = MaterialKind::kUniform;
  s.material.uniform = PhongParams::FromAlbedo({0.6, 0.5, 0.4}, 0.3, 20);
  s.camera.width = s.camera.height = 96;
  s.effects.cast_shadows = CastShadowsEffect{};
  s.effects.specular = SpecularEffect{};
  return s;
}

TEST(CaptureLoop, RecordsEveryPhotoAndRespectsTheRig) {
  CaptureLoopOptions o;
  o.max_photos = 10;
  o.checkpoints = {5, 10};
  o.planner.num_candidates = 32;
  o.planner.limits.min_elevation_deg = 20;
  o.planner.limits.blocked.push_back({Eigen::Vector3d::UnitZ(), 10});
  for (LightStrategy st : {LightStrategy::kSeedBins, LightStrategy::kUncertainty, LightStrategy::kSpiral,
                           LightStrategy::kRandom}) {
    SCOPED_TRACE(LightStrategyName(st));
    const CaptureLoopResult r = RunCaptureLoop(Tiny(), st, o);
    ASSERT_EQ(r.well_determined_fraction.size(), 10u);
    ASSERT_EQ(r.lights_rti.size(), 10u);
    ASSERT_EQ(r.checkpoints.size(), 2u);
    EXPECT_EQ(r.checkpoints[1].photos, 10);
    for (const auto& l : r.lights_rti) EXPECT_TRUE(o.planner.limits.Allows(l));
    for (double f : r.well_determined_fraction) EXPECT_TRUE(f >= 0 && f <= 1);
    EXPECT_GT(r.coverable_area_fraction, 0.05);
    EXPECT_LE(r.coverable_area_fraction, 1.0);
    EXPECT_GT(r.checkpoints[1].albedo_rmse, 0.0);
    EXPECT_LT(r.checkpoints[1].albedo_rmse, 0.05);
    // The first photos are the same for every strategy.
    const CaptureLoopResult spiral = RunCaptureLoop(Tiny(), LightStrategy::kSpiral, o);
    for (int k = 0; k < o.initial_photos; ++k) EXPECT_NEAR((r.lights_rti[k] - spiral.lights_rti[k]).norm(), 0, 1e-12);
  }
}

// Three bands of different materials on a sphere (plan-eval's "sphere" scene). With the
// shared model a vertex's lobe comes from its material: the uncertainty planner asks for
// the lights that show each material a highlight, and does not chase per-vertex lobes
// its materials already settle (valuing light per vertex, it left the third band without
// a highlight and a third of the sphere undetermined at 16 photos).
TEST(CaptureLoop, WithTheSharedModelThePlannerFindsEveryMaterial) {
  Scene s;
  s.seed = 21;
  s.mesh.subdivisions = 4;
  s.material.kind = MaterialKind::kPatches;
  s.material.axis = 0;
  s.material.bands = 3;
  s.material.patches = {PhongParams::FromAlbedo({0.7, 0.385, 0.245}, 0.35, 40),
                        PhongParams::FromAlbedo({0.2, 0.35, 0.5}, 0.25, 15),
                        PhongParams::FromAlbedo({0.54, 0.54, 0.51}, 0.4, 80)};
  s.camera.width = s.camera.height = 320;
  s.effects.cast_shadows = CastShadowsEffect{};
  s.effects.specular = SpecularEffect{};
  s.effects.sensor_noise = SensorNoiseEffect{};
  s.effects.sensor_noise->read_sigma = 0.01;
  CaptureLoopOptions o;
  o.max_photos = 16;
  o.checkpoints = {16};
  o.model = ReflectanceModel::kShared;
  const CaptureLoopResult unc = RunCaptureLoop(s, LightStrategy::kUncertainty, o);
  const CaptureLoopResult spiral = RunCaptureLoop(s, LightStrategy::kSpiral, o);
  const double a = unc.well_determined_visible_fraction.back(), b = spiral.well_determined_visible_fraction.back();
  EXPECT_GE(a, 0.9) << "of the visible area well determined after 16 photos (spiral: " << b << ")";
  EXPECT_GE(a, b - 0.02);
}

TEST(CaptureLoop, RejectsBadOptions) {
  CaptureLoopOptions o;
  o.initial_photos = 0;
  EXPECT_THROW(RunCaptureLoop(Tiny(), LightStrategy::kSpiral, o), InputError);
  o.initial_photos = 4;
  o.max_photos = 2;
  EXPECT_THROW(RunCaptureLoop(Tiny(), LightStrategy::kSpiral, o), InputError);
}

}  // namespace
}  // namespace glint
