#include "core/plan/next_light.h"

#include <gtest/gtest.h>

#include <random>

#include "core/plan/coverage.h"
#include "core/render/shadow_map.h"
#include "core/util/error.h"
#include "tests/core/plan/plan_fixture.h"

namespace glint {
namespace {

using testing_plan::Session;
using testing_plan::SmallScene;

TEST(AzEl, RoundTripsAndFollowsTheRtiAxes) {
  EXPECT_NEAR(AzElFromRti({1, 0, 0}).azimuth_deg, 0, 1e-9);
  EXPECT_NEAR(AzElFromRti({0, 1, 0}).azimuth_deg, 90, 1e-9);  // image up
  EXPECT_NEAR(AzElFromRti({0, 0, 1}).elevation_deg, 90, 1e-9);
  for (double az : {0.0, 33.0, 181.0, 359.0})
    for (double el : {0.0, 10.0, 45.0, 89.0}) {
      const AzEl a = AzElFromRti(RtiFromAzEl(az, el));
      EXPECT_NEAR(a.elevation_deg, el, 1e-9);
      if (el < 89.9) EXPECT_NEAR(a.azimuth_deg, az, 1e-7);
    }
}

TEST(RigLimits, AllowsAndChecks) {
  RigLimits l;
  l.min_elevation_deg = 20;
  l.max_elevation_deg = 70;
  l.blocked.push_back({RtiFromAzEl(90, 45), 10});
  EXPECT_TRUE(l.Allows(RtiFromAzEl(0, 45)));
  EXPECT_FALSE(l.Allows(RtiFromAzEl(0, 10)));
  EXPECT_FALSE(l.Allows(RtiFromAzEl(0, 80)));
  EXPECT_FALSE(l.Allows(RtiFromAzEl(92, 47)));
  EXPECT_FALSE(l.Allows(Eigen::Vector3d(NAN, 0, 1)));
  RigLimits bad;
  bad.min_elevation_deg = 50;
  bad.max_elevation_deg = 40;
  EXPECT_THROW(bad.Check(), InputError);
}

TEST(SuggestLights, NeverViolatesTheRigLimits) {
  const CaptureRenderer r(SmallScene(BuiltinMesh::kSphere, 3, 96));
  auto f = Session(r, {{0.3, 0.2, 0.93}, {-0.5, 0.3, 0.8}, {0.1, -0.6, 0.79}});
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 12; ++trial) {
    PlannerOptions po;
    po.method = trial % 2 ? PlannerMethod::kSeedBins : PlannerMethod::kUncertainty;
    po.num_candidates = 48;
    po.top_k = 4;
    po.limits.min_elevation_deg = 5 + 40 * u(rng);
    po.limits.max_elevation_deg = po.limits.min_elevation_deg + 5 + (85 - po.limits.min_elevation_deg) * u(rng);
    for (int b = 0; b < 3; ++b) po.limits.blocked.push_back({RtiFromAzEl(360 * u(rng), 90 * u(rng)), 5 + 20 * u(rng)});
    if (trial % 3 == 0) {
      for (int k = 0; k < 30; ++k) po.limits.reachable.push_back(RtiFromAzEl(360 * u(rng), 90 * u(rng)));
    }
    const PlanResult plan = SuggestLights(f->GetMesh(), f->GetCamera(), f->Geometry(), f->Photos(), f->Model(),
                                          FitOptions{}, SamplerOptions{}, po);
    for (const auto& s : plan.suggestions) {
      EXPECT_TRUE(po.limits.Allows(s.dir_rti)) << "trial " << trial << " az " << s.azel.azimuth_deg << " el "
                                               << s.azel.elevation_deg;
      if (!po.limits.reachable.empty()) {
        bool in_set = false;
        for (const auto& d : po.limits.reachable) in_set |= (d.normalized() - s.dir_rti).norm() < 1e-9;
        EXPECT_TRUE(in_set) << "trial " << trial << ": suggestion not in the reachable set";
      }
      EXPECT_NEAR(s.dir_rti.norm(), 1.0, 1e-9);
    }
    EXPECT_LE(static_cast<int>(plan.suggestions.size()), po.top_k);
  }
  PlannerOptions none;
  none.limits.min_elevation_deg = 10;
  none.limits.blocked.push_back({Eigen::Vector3d::UnitZ(), 179});
  const PlanResult empty = SuggestLights(f->GetMesh(), f->GetCamera(), f->Geometry(), f->Photos(), f->Model(),
                                         FitOptions{}, SamplerOptions{}, none);
  EXPECT_TRUE(empty.stop);
  EXPECT_TRUE(empty.suggestions.empty());
}

TEST(SuggestLights, AShadowedRegionDrawsTheSuggestionTowardsLightsThatReachIt) {
  // The relief's ridge (at x = +0.35) shadows the ground beyond it from lights low on
  // the -x side (azimuth ~180 deg); all photos come from that side.
  const CaptureRenderer r(SmallScene(BuiltinMesh::kConcave, 3, 128));
  std::vector<Eigen::Vector3d> lights;
  for (double az : {150.0, 170.0, 190.0, 210.0})
    for (double el : {20.0, 35.0}) lights.push_back(RtiFromAzEl(az, el));
  auto f = Session(r, lights);
  const Mesh& mesh = f->GetMesh();
  // Vertices shadowed in every photo.
  std::vector<int> dark;
  for (int v = 0; v < mesh.NumVertices(); ++v) {
    if (!f->Geometry().visible[v]) continue;
    bool always = true;
    for (const auto& p : *f->Photos().Floats()) always &= (p.flags[v] & kSampleShadowed) != 0;
    if (always) dark.push_back(v);
  }
  ASSERT_GT(dark.size(), 20u) << "the scene must have a region no photo lit";
  PlannerOptions po;
  po.num_candidates = 96;
  const PlanResult plan =
      SuggestLights(mesh, f->GetCamera(), f->Geometry(), f->Photos(), f->Model(), FitOptions{}, SamplerOptions{}, po);
  ASSERT_FALSE(plan.suggestions.empty());
  auto lit_fraction = [&](const Eigen::Vector3d& rti) {
    const Eigen::Vector3d l = f->GetCamera().LightDirWorldFromRti(rti);
    const ShadowMap sm(mesh, l);
    int lit = 0;
    for (int v : dark) {
      const double nl = f->Geometry().normal_world[v].dot(l);
      lit += nl > 0.2 && !sm.Occluded(mesh.positions[v].cast<double>(), nl);
    }
    return static_cast<double>(lit) / dark.size();
  };
  const double best = lit_fraction(plan.suggestions.front().dir_rti);
  EXPECT_GT(best, 0.5) << "top suggestion az " << plan.suggestions.front().azel.azimuth_deg << " el "
                       << plan.suggestions.front().azel.elevation_deg;
  // And the side already used would not reach them.
  EXPECT_LT(lit_fraction(RtiFromAzEl(180, 25)), 0.2);
}

// The cache (per-candidate shadow tests kept between calls) changes nothing; and an
// area-proportional subset of vertices estimates the same gains and the same best
// directions as every vertex.
TEST(SuggestLights, CacheAndVertexSubsetKeepTheSuggestions) {
  const CaptureRenderer r(SmallScene(BuiltinMesh::kConcave, 3, 128));
  std::vector<Eigen::Vector3d> lights;
  for (double az : {150.0, 170.0, 190.0, 210.0})
    for (double el : {20.0, 35.0}) lights.push_back(RtiFromAzEl(az, el));
  auto f = Session(r, lights);
  int visible = 0;
  for (int v = 0; v < f->GetMesh().NumVertices(); ++v) visible += f->Geometry().visible[v];
  PlannerOptions all;
  all.num_candidates = 96;
  all.top_k = 5;
  all.max_plan_vertices = 0;
  auto plan = [&](const PlannerOptions& po, PlannerCache* cache) {
    return SuggestLights(f->GetMesh(), f->GetCamera(), f->Geometry(), f->Photos(), f->Model(), FitOptions{},
                         SamplerOptions{}, po, cache);
  };
  const PlanResult full = plan(all, nullptr);
  PlannerCache cache;
  const PlanResult cached1 = plan(all, &cache), cached2 = plan(all, &cache);
  EXPECT_LE(cache.vertices.size(), static_cast<std::size_t>(visible));
  EXPECT_GT(cache.vertices.size(), static_cast<std::size_t>(visible) / 2);
  ASSERT_EQ(full.suggestions.size(), cached2.suggestions.size());
  for (std::size_t i = 0; i < full.suggestions.size(); ++i) {
    EXPECT_EQ(full.suggestions[i].dir_rti, cached1.suggestions[i].dir_rti);
    EXPECT_EQ(full.suggestions[i].dir_rti, cached2.suggestions[i].dir_rti);
    EXPECT_DOUBLE_EQ(full.suggestions[i].expected_gain, cached2.suggestions[i].expected_gain);
  }
  PlannerOptions sub = all;
  sub.max_plan_vertices = visible / 4;
  PlannerCache sub_cache;
  const PlanResult part = plan(sub, &sub_cache);
  EXPECT_LE(sub_cache.vertices.size(), static_cast<std::size_t>(sub.max_plan_vertices));
  EXPECT_GT(sub_cache.vertices.size(), static_cast<std::size_t>(sub.max_plan_vertices) / 2);
  ASSERT_FALSE(part.suggestions.empty());
  // The subset's best direction is one of the full evaluation's top 5, and its gain
  // estimate is within 15% of the full one.
  bool among = false;
  for (const auto& s : full.suggestions) among |= s.dir_rti == part.suggestions.front().dir_rti;
  EXPECT_TRUE(among) << "subset best az " << part.suggestions.front().azel.azimuth_deg << " el "
                     << part.suggestions.front().azel.elevation_deg;
  EXPECT_NEAR(part.suggestions.front().gain_fraction, full.suggestions.front().gain_fraction,
              0.15 * full.suggestions.front().gain_fraction);
}

TEST(SuggestLights, SaysStopWhenMorePhotosNoLongerHelp) {
  const CaptureRenderer r(SmallScene(BuiltinMesh::kSphere, 3, 96));
  auto few = Session(r, {{0.3, 0.2, 0.93}, {-0.5, 0.3, 0.8}});
  PlannerOptions po;
  po.num_candidates = 64;
  const PlanResult early = SuggestLights(few->GetMesh(), few->GetCamera(), few->Geometry(), few->Photos(),
                                         few->Model(), FitOptions{}, SamplerOptions{}, po);
  EXPECT_FALSE(early.stop);
  ASSERT_FALSE(early.suggestions.empty());
  EXPECT_GT(early.suggestions.front().gain_fraction, po.stop_gain);
  // A very high threshold: no direction is worth it.
  po.stop_gain = 10.0;
  const PlanResult late = SuggestLights(few->GetMesh(), few->GetCamera(), few->Geometry(), few->Photos(),
                                        few->Model(), FitOptions{}, SamplerOptions{}, po);
  EXPECT_TRUE(late.stop);
  EXPECT_FALSE(late.reason.empty());
  // What the photos leave open shrinks as they accumulate.
  std::vector<Eigen::Vector3d> many;
  for (int i = 0; i < 60; ++i) {
    const double z = 0.2 + 0.8 * std::fmod(0.5 + i * 0.618034, 1.0), phi = i * 2.39996;
    many.push_back({std::sqrt(1 - z * z) * std::cos(phi), std::sqrt(1 - z * z) * std::sin(phi), z});
  }
  auto lots = Session(r, many);
  const FitOptions fo;
  const double open_few = SummarizeCoverage(few->GetMesh(), few->Geometry(), few->Model(), fo).mean_uncertainty;
  const double open_many = SummarizeCoverage(lots->GetMesh(), lots->Geometry(), lots->Model(), fo).mean_uncertainty;
  EXPECT_LT(open_many, 0.7 * open_few);
}

}  // namespace
}  // namespace glint
