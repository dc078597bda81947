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
