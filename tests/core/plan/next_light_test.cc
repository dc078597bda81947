#include "core/plan/next_light.h"
#include "core/fit/sample_store.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "core/plan/coverage.h"
#include "core/render/shadow_map.h"
#include "core/util/error.h"
#include "tests/core/plan/plan_fixture.h"
#include "tests/core/plan/reference_evaluation.h"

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
  PlannerOptions huge_dome;
  huge_dome.limits.reachable.assign(20001, RtiFromAzEl(0, 45));
  EXPECT_THROW(huge_dome.Check(), InputError);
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
        // The suggestion names the dome's lamp: its index in the reachable set.
        ASSERT_GE(s.lamp, 0);
        ASSERT_LT(s.lamp, static_cast<int>(po.limits.reachable.size()));
        EXPECT_LT((po.limits.reachable[s.lamp].normalized() - s.dir_rti).norm(), 1e-9) << "trial " << trial;
      } else {
        EXPECT_EQ(s.lamp, -1);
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

// A dome of near lamps is weighed per vertex: each lamp's direction from each vertex and
// its falloff (its radiance stated at the sphere's centre, as glintd places a dome's
// lamps). After one photo from overhead, lamps 1.25 (2) radii from the centre light only
// a cap of the sphere (half angle acos(1 / 1.25) = 37 degrees, acos(1 / 2) = 60, around
// their direction, against a hemisphere for a distant light along the same direction)
// and would saturate the vertices nearest them ((1.25 / 0.25)^2 = 25, (2 / 1)^2 = 4
// times the light at the centre): each expects far less than the distant light along
// its direction. The same lamps 1000 radii away expect what the distant lights do.
TEST(SuggestLights, NearLampsAreWeighedByTheirDirectionAndFalloffAtEachVertex) {
  const CaptureRenderer r(SmallScene(BuiltinMesh::kSphere, 3, 96));
  auto f = Session(r, {RtiFromAzEl(0, 90)});
  const Mesh& mesh = f->GetMesh();
  const Camera& camera = f->GetCamera();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : mesh.positions) centre += p.cast<double>();
  centre /= mesh.NumVertices();
  double radius = 0;
  for (const auto& p : mesh.positions) radius = std::max(radius, (p.cast<double>() - centre).norm());
  PlannerOptions po;
  po.top_k = 100;
  po.min_separation_deg = 0;
  po.stop_gain = 0;
  for (int k = 0; k < 8; ++k) po.limits.reachable.push_back(RtiFromAzEl(45.0 * k + 10, 35));
  auto gains = [&](double distance_radii) {
    PlannerOptions o = po;
    if (distance_radii > 0)
      for (const auto& d : o.limits.reachable) {
        const double dist = distance_radii * radius;
        o.limits.reachable_lamps.push_back({centre + dist * camera.LightDirWorldFromRti(d), dist});
      }
    const PlanResult plan = SuggestLights(mesh, camera, f->Geometry(), f->Photos(), f->Model(), FitOptions{},
                                          SamplerOptions{}, o);
    // Per lamp (the seed bins can map several bins to one lamp: their sum).
    std::vector<double> g(o.limits.reachable.size(), 0.0);
    for (const LightSuggestion& sg : plan.suggestions) {
      EXPECT_GE(sg.lamp, 0);
      if (sg.lamp >= 0) g[sg.lamp] += sg.gain_fraction;
    }
    return g;
  };
  const std::vector<double> distant = gains(0), close = gains(1.25), mid = gains(2), far = gains(1000);
  std::printf("| lamp | distant gain | lamps at 1.25 r | lamps at 2 r | lamps at 1000 r |\n|---|---|---|---|---|\n");
  for (std::size_t k = 0; k < distant.size(); ++k)
    std::printf("| %zu | %.5f | %.5f | %.5f | %.5f |\n", k + 1, distant[k], close[k], mid[k], far[k]);
  for (std::size_t k = 0; k < distant.size(); ++k) {
    ASSERT_GT(distant[k], 1e-3) << "lamp " << k + 1 << ": the sphere's sides are open";
    EXPECT_NEAR(far[k], distant[k], 0.02 * distant[k]) << "lamp " << k + 1;
    EXPECT_LT(close[k], 0.5 * distant[k]) << "lamp " << k + 1;
    EXPECT_LT(mid[k], 0.5 * distant[k]) << "lamp " << k + 1;
    EXPECT_GE(close[k], 0) << "lamp " << k + 1;
  }
  // The seed bins take a near lamp's direction from each vertex too: 1000 radii out the
  // lamps want what the distant lights want, but for the few vertices on a bin's edge
  // (the icosphere has many exactly there) that the lamps' 1e-3 parallax moves across
  // it: at most 1% of the visible area per lamp.
  po.method = PlannerMethod::kSeedBins;
  const std::vector<double> bins_distant = gains(0), bins_far = gains(1000);
  double total_distant = 0, total_far = 0;
  for (std::size_t k = 0; k < bins_distant.size(); ++k) {
    EXPECT_NEAR(bins_far[k], bins_distant[k], 0.01) << "seed bins, lamp " << k + 1;
    total_distant += bins_distant[k];
    total_far += bins_far[k];
  }
  EXPECT_GT(total_distant, 0.1);
  EXPECT_NEAR(total_far, total_distant, 0.01);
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
  EXPECT_LE(cache.PlanVertices().size(), static_cast<std::size_t>(visible));
  EXPECT_GT(cache.PlanVertices().size(), static_cast<std::size_t>(visible) / 2);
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
  EXPECT_LE(sub_cache.PlanVertices().size(), static_cast<std::size_t>(sub.max_plan_vertices));
  EXPECT_GT(sub_cache.PlanVertices().size(), static_cast<std::size_t>(sub.max_plan_vertices) / 2);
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

// The incremental evaluation (closed-form updates, gains kept per vertex between
// calls) against the reference (everything rebuilt, an LDLT solve per candidate and
// vertex), on simulated sessions that grow photo by photo as the live fit runs them
// (sample, bounded refinement, plan), then converge, lose a photo and change the lamp
// colour. Tolerance: gains within 1e-9 relative (plus 1e-12 of the visible area) and
// the same ranked directions.
void ExpectSamePlans(const PlanResult& ref, const PlanResult& inc, const std::string& what) {
  ASSERT_EQ(ref.suggestions.size(), inc.suggestions.size()) << what;
  EXPECT_EQ(ref.stop, inc.stop) << what;
  const double scale = ref.suggestions.empty() ? 0 : std::abs(ref.suggestions.front().expected_gain);
  for (std::size_t i = 0; i < ref.suggestions.size(); ++i) {
    const LightSuggestion& a = ref.suggestions[i];
    const LightSuggestion& b = inc.suggestions[i];
    const double tol = 1e-9 * std::abs(a.expected_gain) + 1e-12 * scale + 1e-300;
    EXPECT_NEAR(a.expected_gain, b.expected_gain, tol) << what << ", rank " << i;
    // Equal directions, or a tie within the tolerance.
    if (a.dir_rti != b.dir_rti) {
      EXPECT_NEAR(a.expected_gain, b.expected_gain, tol) << what << ", rank " << i << ": different directions";
      ASSERT_LT(i + 1, ref.suggestions.size()) << what << ", rank " << i << ": different last directions";
    }
  }
}

struct IncrementalCase {
  const char* name;
  BuiltinMesh mesh;
  int subdivisions, image;
  int max_plan_vertices;
};

TEST(SuggestLights, IncrementalEvaluationMatchesTheReference) {
  const IncrementalCase cases[] = {{"sphere", BuiltinMesh::kSphere, 3, 96, 8192},
                                   {"relief (cast shadows)", BuiltinMesh::kConcave, 3, 128, 8192},
                                   {"bumpy sphere, a vertex subset", BuiltinMesh::kBumpySphere, 3, 128, 300}};
  // Both models: the shared one adds its materials' information (PlannerOptions::shared_materials).
  for (const ReflectanceModel model : {ReflectanceModel::kPerVertex, ReflectanceModel::kShared})
  for (const auto& c : cases) {
    SCOPED_TRACE(std::string(c.name) + ", " + ReflectanceModelName(model) + " model");
    const CaptureRenderer r(SmallScene(c.mesh, c.subdivisions, c.image));
    FitterOptions fo;
    fo.model = model;
    Fitter fitter(r.Capture().mesh, r.Capture().camera, fo);
    PlannerOptions po;
    po.num_candidates = 96;
    po.top_k = 60;  // a long ranked list
    po.min_separation_deg = 0;
    PlannerOptions top3;  // and the default three, 10 degrees apart
    top3.num_candidates = 96;
    po.shared_materials = top3.shared_materials = model == ReflectanceModel::kShared;
    for (PlannerOptions* o : {&po, &top3}) o->max_plan_vertices = c.max_plan_vertices;
    PlannerCache inc_cache, ref_cache;
    // Both plans; returns how many vertices the first incremental call evaluated.
    auto plans = [&](const SampleSet& photos, const std::string& what) {
      int evaluated = -1;
      for (const PlannerOptions& o : {po, top3}) {
        const PlanResult ref = testing::SuggestLightsReference(fitter.GetMesh(), fitter.GetCamera(), fitter.Geometry(),
                                                               photos, fitter.Model(), fo.fit, fo.sampler, o, &ref_cache);
        const PlanResult inc = SuggestLights(fitter.GetMesh(), fitter.GetCamera(), fitter.Geometry(), photos,
                                             fitter.Model(), fo.fit, fo.sampler, o, &inc_cache);
        ExpectSamePlans(ref, inc, what + (o.top_k == po.top_k ? " (60 ranked)" : " (top 3)"));
        if (evaluated < 0) evaluated = inc_cache.LastCall().vertices_evaluated;
      }
      return evaluated;
    };
    plans(fitter.Photos(), "no photo");
    const Eigen::Vector3d lights[] = {RtiFromAzEl(30, 40),  RtiFromAzEl(150, 25), RtiFromAzEl(260, 60),
                                      RtiFromAzEl(200, 15), RtiFromAzEl(80, 75),  RtiFromAzEl(330, 20),
                                      RtiFromAzEl(120, 50), RtiFromAzEl(10, 85)};
    int evaluated_last = -1;
    for (int i = 0; i < 8; ++i) {
      const SimulatedPhoto p = r.Render(lights[i], i);
      fitter.AddSamples(fitter.SamplePhotoOnly(PhotoFromImage(p.image, PhotoOptions{}, p.light.photo_path), p.light));
      fitter.Refine(fo.incremental_steps);
      evaluated_last = plans(fitter.Photos(), "after photo " + std::to_string(i + 1));
    }
    EXPECT_GT(evaluated_last, 0);
    // Nothing changed: nothing is evaluated again, and the plan is the same.
    EXPECT_EQ(plans(fitter.Photos(), "again, unchanged"), 0);
    EXPECT_GT(inc_cache.LastCall().vertices_reused, 0);
    EXPECT_FALSE(inc_cache.LastCall().shadow_tests_computed);
    fitter.Converge();
    plans(fitter.Photos(), "converged");
    // A photo removed (fewer photos than folded: every vertex refolded).
    ASSERT_NE(fitter.Photos().Floats(), nullptr);  // no backend: the Fitter keeps float photos
    std::vector<PhotoSamples> fewer = *fitter.Photos().Floats();
    fewer.erase(fewer.begin() + 2);
    plans(fewer, "a photo removed");
    // The lamp's colour changes (it weighs every candidate's sample).
    std::vector<PhotoSamples> tinted = *fitter.Photos().Floats();
    tinted.back().light_rgb = Eigen::Vector3d(0.9, 0.8, 1.1);
    plans(tinted, "another lamp colour");
    // Another noise level (it scales every sample's information).
    po.noise_sigma = top3.noise_sigma = 0.02;
    plans(fitter.Photos(), "another noise level");
    // The same photos in the compact store (as the float backends keep them, here all
    // spilled to disk): the planner reads only flags and lights, so the same plans.
    SampleStoreOptions so;
    so.spill = SpillPolicy::kAlways;
    SampleStore store(so);
    store.Reset(fitter.GetMesh().NumVertices());
    for (const PhotoSamples& ps : *fitter.Photos().Floats()) store.Append(ps);
    PlannerCache store_cache;
    for (const PlannerOptions& o : {po, top3}) {
      const PlanResult ref = testing::SuggestLightsReference(fitter.GetMesh(), fitter.GetCamera(), fitter.Geometry(),
                                                             fitter.Photos(), fitter.Model(), fo.fit, fo.sampler, o);
      const PlanResult inc = SuggestLights(fitter.GetMesh(), fitter.GetCamera(), fitter.Geometry(), store,
                                           fitter.Model(), fo.fit, fo.sampler, o, &store_cache);
      ExpectSamePlans(ref, inc, "from the spilled store");
    }
  }
}

// The seed bins computed once per candidate instead of per vertex: the same bins,
// the same sums in the same order, so the same suggestions exactly.
TEST(SuggestLights, FastSeedBinsMatchTheReference) {
  const CaptureRenderer r(SmallScene(BuiltinMesh::kConcave, 3, 128));
  const FitterOptions fo;
  Fitter fitter(r.Capture().mesh, r.Capture().camera, fo);
  PlannerOptions po;
  po.method = PlannerMethod::kSeedBins;
  po.top_k = 50;
  po.min_separation_deg = 0;
  PlannerCache cache;
  for (int i = 0; i < 6; ++i) {
    SCOPED_TRACE("photos: " + std::to_string(i));
    for (const bool reachable : {false, true}) {
      PlannerOptions o = po;
      if (reachable)
        for (int k = 0; k < 40; ++k) o.limits.reachable.push_back(RtiFromAzEl(37.0 * k, 12 + 1.9 * k));
      const PlanResult ref = testing::SuggestLightsReference(fitter.GetMesh(), fitter.GetCamera(), fitter.Geometry(),
                                                             fitter.Photos(), fitter.Model(), fo.fit, fo.sampler, o);
      const PlanResult fast = SuggestLights(fitter.GetMesh(), fitter.GetCamera(), fitter.Geometry(), fitter.Photos(),
                                            fitter.Model(), fo.fit, fo.sampler, o, &cache);
      ASSERT_EQ(ref.suggestions.size(), fast.suggestions.size());
      EXPECT_FALSE(ref.suggestions.empty());
      for (std::size_t k = 0; k < ref.suggestions.size(); ++k) {
        EXPECT_EQ(ref.suggestions[k].dir_rti, fast.suggestions[k].dir_rti) << "rank " << k;
        EXPECT_EQ(ref.suggestions[k].expected_gain, fast.suggestions[k].expected_gain) << "rank " << k;
      }
    }
    const SimulatedPhoto p = r.Render(RtiFromAzEl(50.0 + 67 * i, 20.0 + 9 * i), i);
    fitter.AddSamples(fitter.SamplePhotoOnly(PhotoFromImage(p.image, PhotoOptions{}, p.light.photo_path), p.light));
    fitter.Refine(fo.incremental_steps);
  }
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
