#include "core/fit/shared_lobes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <set>

#include "core/fit/fitter.h"
#include "core/fit/simd_fitter.h"
#include "core/render/renderer.h"
#include "core/sim/builtin_meshes.h"
#include "tests/core/fit/rendered_capture.h"
#include "tests/core/fit/shared_lobes_scenes.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

using testing::AroundAxis;
using Capture = testing::SharedCapture;
using testing::Covered;
using testing::FitAll;
using testing::kImageSize;
using testing::Options;
using testing::PhotoOf;
using testing::RenderCapture;

void Dump(const Fitter& f) {
  const auto& r = f.SharedFit();
  std::printf("noise %g evidence %d heldout:", r.noise_sigma, r.num_evidence_vertices);
  for (const auto& g : r.heldout_cost) {
    std::printf(" [");
    for (double h : g) std::printf(" %.1f", h);
    std::printf(" ]");
  }
  std::printf("\n");
  for (const auto& m : r.materials)
    std::printf("  material alpha %.2f sigma %.3f ks %.4f sigma %.4f spread %.3f vertices %d evidence %d\n", m.shininess,
                m.log_shininess_sigma, m.ks, m.ks_sigma, m.ks_spread, m.num_vertices, m.num_evidence_vertices);
}

struct KsScore {
  double within_10pct = 0;  // share of vertices with |ks - truth| <= 10% of truth
  double mean_signed = 0;   // mean (ks - truth) / truth
};

KsScore ScoreKs(const std::vector<VertexModel>& model, const std::vector<PhongParams>& truth,
                const std::vector<int>& vertices) {
  KsScore s;
  for (int v : vertices) {
    const double e = (model[v].params.ks - truth[v].ks) / truth[v].ks;
    s.within_10pct += std::abs(e) <= 0.10;
    s.mean_signed += e;
  }
  s.within_10pct /= vertices.size();
  s.mean_signed /= vertices.size();
  return s;
}

const PhongParams kShiny = PhongParams::FromAlbedo({0.3, 0.25, 0.2}, 0.4, 200.0);

// The point of the model: one sharp lobe over a sphere under 16 lights. Alone, few
// vertices see the lobe well enough to determine it; pooled, the shininess is found
// within a few percent and every covered vertex's ks follows.
TEST(SharedLobes, OneSharpMaterialIsDeterminedByThePoolWherePerVertexFittingIsNot) {
  const Capture c = RenderCapture([](const Eigen::Vector3f&) { return kShiny; }, 16, 0.005, 1);
  const Fitter f = FitAll(c, ReflectanceModel::kShared);
  Dump(f);
  const SharedLobeFit& fit = f.SharedFit();
  ASSERT_EQ(fit.materials.size(), 1u);
  EXPECT_NEAR(fit.materials[0].shininess, 200.0, 0.05 * 200.0);
  EXPECT_TRUE(fit.materials[0].determined);
  EXPECT_LT(fit.materials[0].log_shininess_sigma, 0.05);
  // The photos' noise, partly averaged by the sampler's bilinear read.
  EXPECT_GT(fit.noise_sigma, 0.002);
  EXPECT_LT(fit.noise_sigma, 0.006);

  const std::vector<int> covered = Covered(f);
  ASSERT_GT(covered.size(), 500u);
  int per_vertex_lobes = 0, shared_well = 0, per_vertex_well = 0;
  for (int v : covered) {
    per_vertex_lobes += (f.PerVertexModel()[v].determined & kShininessDetermined) != 0;
    shared_well += f.Model()[v].coverage == Coverage::kWellDetermined;
    per_vertex_well += f.PerVertexModel()[v].coverage == Coverage::kWellDetermined;
    EXPECT_LT((f.Model()[v].params.Albedo() - kShiny.Albedo()).norm(), 0.03) << v;
  }
  const KsScore shared = ScoreKs(f.Model(), c.truth, covered);
  const KsScore per_vertex = ScoreKs(f.PerVertexModel(), c.truth, covered);
  EXPECT_GE(shared.within_10pct, 0.9);
  EXPECT_LT(std::abs(shared.mean_signed), 0.03);
  EXPECT_LT(per_vertex_lobes, 0.5 * covered.size()) << "the scene must be one where per-vertex fitting stalls";
  EXPECT_LT(per_vertex.within_10pct, shared.within_10pct);
  std::printf("covered %zu: per-vertex lobes %d, well determined %d; shared well determined %d; ks within 10%%: %.3f "
              "(per-vertex %.3f), mean signed %.4f (per-vertex %.4f)\n",
              covered.size(), per_vertex_lobes, per_vertex_well, shared_well, shared.within_10pct,
              per_vertex.within_10pct, shared.mean_signed, per_vertex.mean_signed);
  EXPECT_GT(shared_well, per_vertex_well);
}

// Two materials with the same albedo and different shininess (bands along y): the
// held-out cost keeps the split, and the labels follow the bands.
TEST(SharedLobes, TwoMaterialsWithTheSameAlbedoAreSplit) {
  const PhongParams broad = PhongParams::FromAlbedo({0.3, 0.3, 0.3}, 0.3, 25.0);
  const PhongParams sharp = PhongParams::FromAlbedo({0.3, 0.3, 0.3}, 0.5, 400.0);
  const Capture c = RenderCapture([&](const Eigen::Vector3f& p) { return p.y() > 0 ? sharp : broad; }, 24, 0.005, 2);
  const Fitter f = FitAll(c, ReflectanceModel::kShared);
  Dump(f);
  const SharedLobeFit& fit = f.SharedFit();
  // The two largest materials are the bands; any other (the band edge, where the
  // renderer blends the two) holds few vertices.
  ASSERT_GE(fit.materials.size(), 2u) << "held-out costs: " << ::testing::PrintToString(fit.heldout_cost);
  std::vector<int> order(fit.materials.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = static_cast<int>(k);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return fit.materials[a].num_evidence_vertices > fit.materials[b].num_evidence_vertices;
  });
  const int lo = fit.materials[order[0]].shininess < fit.materials[order[1]].shininess ? order[0] : order[1];
  const int hi = lo == order[0] ? order[1] : order[0];
  EXPECT_NEAR(fit.materials[lo].shininess, 25.0, 0.1 * 25.0);
  EXPECT_NEAR(fit.materials[hi].shininess, 400.0, 0.1 * 400.0);
  int others = 0;
  for (std::size_t k = 2; k < order.size(); ++k) others += fit.materials[order[k]].num_vertices;
  EXPECT_LT(others, 0.05 * c.mesh.NumVertices());
  const std::vector<int> covered = Covered(f);
  int right = 0, counted = 0;
  for (int v : covered) {
    if (std::abs(c.mesh.positions[v].y()) < 0.1f) continue;  // the band edge
    ++counted;
    right += fit.material[v] == (c.mesh.positions[v].y() > 0 ? hi : lo);
  }
  EXPECT_GE(right, 0.9 * counted);
  const KsScore s = ScoreKs(f.Model(), c.truth, covered);
  EXPECT_GE(s.within_10pct, 0.85);
  EXPECT_LT(std::abs(s.mean_signed), 0.05);
}

// A matte object: no lobe is invented (ks near 0 everywhere), no second material.
TEST(SharedLobes, AMatteObjectGetsNoLobe) {
  const PhongParams matte = PhongParams::FromAlbedo({0.5, 0.4, 0.3}, 0.0, 1.0);
  const Capture c = RenderCapture([&](const Eigen::Vector3f&) { return matte; }, 16, 0.005, 3);
  const Fitter f = FitAll(c, ReflectanceModel::kShared);
  Dump(f);
  EXPECT_LE(f.SharedFit().materials.size(), 1u);
  for (int v : Covered(f)) {
    EXPECT_LT(f.Model()[v].params.ks, 0.02) << v;
    EXPECT_LT((f.Model()[v].params.Albedo() - matte.Albedo()).norm(), 0.03) << v;
  }
}

// Nothing seen renders black: vertices without a usable sample (the far side, the
// grazing rim) inherit their neighbours' albedo and lobe, flagged; every value finite.
TEST(SharedLobes, VerticesWithoutSamplesInheritAndAreFlagged) {
  const Capture c = RenderCapture([](const Eigen::Vector3f&) { return kShiny; }, 16, 0.005, 4);
  const Fitter f = FitAll(c, ReflectanceModel::kShared);
  int inherited = 0, unseen = 0;
  for (int v = 0; v < c.mesh.NumVertices(); ++v) {
    const VertexModel& m = f.Model()[v];
    ASSERT_TRUE(std::isfinite(m.params.kd) && std::isfinite(m.params.ks) && std::isfinite(m.params.shininess)) << v;
    EXPECT_GE(m.params.shininess, kMinShininess);
    EXPECT_LE(m.params.shininess, kMaxShininess);
    if (f.PerVertexModel()[v].num_usable > 0) {
      EXPECT_FALSE(m.determined & kAlbedoInherited) << v;
      continue;
    }
    ++unseen;
    EXPECT_EQ(f.PerVertexModel()[v].params.kd, 0.0) << "the per-vertex fit leaves it black";
    ASSERT_TRUE(m.determined & kAlbedoInherited) << v;
    EXPECT_FALSE(m.determined & kAlbedoDetermined) << v;
    EXPECT_EQ(m.coverage, Coverage::kNone);
    ++inherited;
    EXPECT_LT((m.params.Albedo() - kShiny.Albedo()).norm(), 0.05) << v;
    EXPECT_TRUE(m.determined & kSpecularInherited) << v;
    EXPECT_NEAR(m.params.ks, kShiny.ks, 0.1) << v;
  }
  EXPECT_GT(unseen, 500);
  EXPECT_EQ(inherited, unseen);
}

// The per-vertex model stays the default of the library and what kPerVertex gives.
TEST(SharedLobes, ThePerVertexModelIsUnchanged) {
  const Capture c = RenderCapture([](const Eigen::Vector3f&) { return kShiny; }, 8, 0.005, 5);
  EXPECT_EQ(FitterOptions{}.model, ReflectanceModel::kPerVertex);
  const Fitter a = FitAll(c, ReflectanceModel::kPerVertex);
  const Fitter b = FitAll(c, ReflectanceModel::kShared);
  EXPECT_TRUE(a.SharedFit().materials.empty());
  ASSERT_EQ(a.Model().size(), b.PerVertexModel().size());
  for (std::size_t v = 0; v < a.Model().size(); ++v) {
    EXPECT_EQ(a.Model()[v].params.ks, b.PerVertexModel()[v].params.ks) << v;
    EXPECT_EQ(a.Model()[v].params.kd, b.PerVertexModel()[v].params.kd) << v;
    EXPECT_EQ(a.Model()[v].determined, b.PerVertexModel()[v].determined) << v;
  }
}

// After a photo the Fitter's live update keeps the materials and adds the photo to every
// vertex's running sums: close to the full fit over the same photos, which a background
// refinement (Converge) then gives.
TEST(SharedLobes, TheLiveUpdateFollowsTheFullFit) {
  const Capture c = RenderCapture([](const Eigen::Vector3f&) { return kShiny; }, 24, 0.005, 6);
  Fitter live(c.mesh, c.camera, Options(ReflectanceModel::kShared));
  for (int i = 0; i < 18; ++i) live.AddPhoto(c.photos[i], c.lights[i]);
  live.Converge();  // a full fit: the materials chosen from 18 photos
  ASSERT_EQ(live.SharedFit().materials_photos, 18);
  const std::vector<VertexModel> before = live.Model();
  for (int i = 18; i < 24; ++i) live.AddPhoto(c.photos[i], c.lights[i]);
  EXPECT_EQ(live.SharedFit().num_photos, 24);
  EXPECT_EQ(live.SharedFit().materials_photos, 18) << "the live update keeps the materials";
  const Fitter full = FitAll(c, ReflectanceModel::kShared);
  ASSERT_EQ(full.SharedFit().materials.size(), 1u);
  int compared = 0, close = 0, moved = 0;
  for (int v : Covered(full)) {
    const VertexModel &a = live.Model()[v], &b = full.Model()[v];
    EXPECT_EQ(a.num_usable, b.num_usable) << v;
    if (!(b.determined & kKsDetermined)) continue;
    ++compared;
    close += std::abs(a.params.ks - b.params.ks) <= 0.05 * b.params.ks &&
             (a.params.Albedo() - b.params.Albedo()).norm() < 0.01;
    moved += a.num_usable != before[v].num_usable && !a.converged;
  }
  ASSERT_GT(compared, 50);
  EXPECT_GE(close, 0.9 * compared);
  EXPECT_GT(moved, 0) << "touched vertices wait for the background refinement";
  live.Converge();
  EXPECT_EQ(live.SharedFit().materials_photos, 24);
  EXPECT_NEAR(live.SharedFit().materials[0].shininess, full.SharedFit().materials[0].shininess,
              0.01 * full.SharedFit().materials[0].shininess);
}

// With the full fit left to the background (LiveFit's set-up), every photo past
// max_live_photos still takes the live update; the next background refinement fits
// the materials again from all photos.
TEST(SharedLobes, WithTheFullFitInTheBackgroundEveryPhotoTakesTheLiveUpdate) {
  const Capture c = RenderCapture([](const Eigen::Vector3f&) { return kShiny; }, 24, 0.005, 6);
  FitterOptions options = Options(ReflectanceModel::kShared);
  options.shared.max_live_photos = 2;
  options.shared.full_fit_in_background = true;
  Fitter live(c.mesh, c.camera, options);
  for (int i = 0; i < 12; ++i) live.AddPhoto(c.photos[i], c.lights[i]);
  live.Converge();
  ASSERT_EQ(live.SharedFit().materials_photos, 12);
  for (int i = 12; i < 24; ++i) live.AddPhoto(c.photos[i], c.lights[i]);
  EXPECT_EQ(live.SharedFit().num_photos, 24) << "every photo's samples reach the shared model";
  EXPECT_EQ(live.SharedFit().materials_photos, 12) << "12 photos past max_live_photos = 2: still the live update";
  live.Converge();
  EXPECT_EQ(live.SharedFit().materials_photos, 24);

  options.shared.full_fit_in_background = false;  // the bounded drift: a full fit after 2 photos
  Fitter bounded(c.mesh, c.camera, options);
  for (int i = 0; i < 12; ++i) bounded.AddPhoto(c.photos[i], c.lights[i]);
  bounded.Converge();
  for (int i = 12; i < 16; ++i) bounded.AddPhoto(c.photos[i], c.lights[i]);
  EXPECT_GT(bounded.SharedFit().materials_photos, 12);
}

// The live update reads only the new photo and the shared model: the per-vertex refit
// of the vertices the photo touched waits for the next round, which does it.
TEST(SharedLobes, ThePerVertexRefitWaitsForTheNextRound) {
  const Capture c = RenderCapture([](const Eigen::Vector3f&) { return kShiny; }, 12, 0.005, 6);
  Fitter f(c.mesh, c.camera, Options(ReflectanceModel::kShared));
  for (int i = 0; i < 10; ++i) f.AddPhoto(c.photos[i], c.lights[i]);
  f.Converge();
  ASSERT_EQ(f.SharedFit().materials_photos, 10);
  const std::vector<VertexModel> per_vertex = f.PerVertexModel();
  for (int i = 10; i < 12; ++i) f.AddPhoto(c.photos[i], c.lights[i]);
  ASSERT_EQ(f.SharedFit().num_photos, 12) << "both photos went through the live update";
  int touched = 0;
  for (int v = 0; v < f.GetMesh().NumVertices(); ++v) {
    touched += f.LastRefined()[v];
    ASSERT_EQ(f.PerVertexModel()[v].num_usable, per_vertex[v].num_usable) << "vertex " << v << " refitted in the foreground";
    ASSERT_EQ(f.PerVertexModel()[v].params.ks, per_vertex[v].params.ks) << v;
  }
  ASSERT_GT(touched, 100);
  f.Refine(1, RefineScope::kUnconverged);  // a background round
  int refitted = 0, with_both = 0;
  for (int v = 0; v < f.GetMesh().NumVertices(); ++v) {
    const VertexModel& m = f.PerVertexModel()[v];
    refitted += m.num_usable > per_vertex[v].num_usable;
    with_both += m.num_usable == f.Model()[v].num_usable;
  }
  EXPECT_EQ(refitted, touched) << "every vertex the two photos touched is refitted in the round";
  EXPECT_EQ(with_both, f.GetMesh().NumVertices()) << "both models count the same samples after the round";
  EXPECT_EQ(f.SharedFit().materials_photos, 12) << "and the round fits the shared model in full";
}

// Every vertex of a shared model is finite, bounded and flagged consistently.
void ExpectSaneShared(const Fitter& f) {
  for (int v = 0; v < f.GetMesh().NumVertices(); ++v) {
    const VertexModel& m = f.Model()[v];
    ASSERT_TRUE(std::isfinite(m.params.kd) && m.params.kd >= 0) << v;
    ASSERT_TRUE(m.params.color.allFinite()) << v;
    ASSERT_TRUE(std::isfinite(m.params.ks) && m.params.ks >= 0 && m.params.ks <= kMaxKs) << v;
    ASSERT_TRUE(m.params.shininess >= kMinShininess && m.params.shininess <= kMaxShininess) << v;
    ASSERT_TRUE(m.albedo_sigma.allFinite() && std::isfinite(m.ks_sigma) && std::isfinite(m.log_shininess_sigma)) << v;
    ASSERT_TRUE(std::isfinite(m.rms)) << v;
    EXPECT_EQ(m.coverage != Coverage::kNone, (m.determined & kAlbedoDetermined) != 0) << v;
    if (m.coverage == Coverage::kWellDetermined) EXPECT_TRUE(m.determined & kKsDetermined) << v;
    if (m.determined & kShininessDetermined) EXPECT_TRUE(m.determined & kKsDetermined) << v;
    if (m.determined & kAlbedoInherited) EXPECT_EQ(m.num_usable, 0) << v;
  }
  for (const auto& mat : f.SharedFit().materials) {
    EXPECT_TRUE(mat.shininess >= kMinShininess && mat.shininess <= kMaxShininess);
    EXPECT_TRUE(std::isfinite(mat.ks) && std::isfinite(mat.ks_sigma) && std::isfinite(mat.log_shininess_sigma));
  }
}

// A lobe at the shininess bound (alpha 9000: a mirror that no lamp of 24 hits exactly):
// finite and bounded, and the material's shininess is not claimed beyond what the pool shows.
TEST(SharedLobes, ALobeAtTheShininessBoundIsFiniteAndBounded) {
  const PhongParams mirror = PhongParams::FromAlbedo({0.2, 0.2, 0.2}, 0.6, 9000.0);
  const Capture c = RenderCapture([&](const Eigen::Vector3f&) { return mirror; }, 24, 0.005, 7);
  const Fitter f = FitAll(c, ReflectanceModel::kShared);
  Dump(f);
  ExpectSaneShared(f);
  for (int v : Covered(f)) EXPECT_LT((f.Model()[v].params.Albedo() - mirror.Albedo()).norm(), 0.03) << v;
}

// A material seen only at grazing angles (the sphere's rim band, 65-90 degrees from the
// view): finite, bounded, flagged; the rest of the sphere keeps its own material.
TEST(SharedLobes, AMaterialSeenOnlyAtGrazingAnglesIsFiniteAndFlagged) {
  const PhongParams rim = PhongParams::FromAlbedo({0.5, 0.3, 0.1}, 0.3, 40.0);
  const Capture c = RenderCapture(
      [&](const Eigen::Vector3f& p) { return p.z() < std::cos(65 * M_PI / 180) ? rim : kShiny; }, 24, 0.005, 8);
  const Fitter f = FitAll(c, ReflectanceModel::kShared);
  Dump(f);
  ExpectSaneShared(f);
  int centre = 0, centre_right = 0;
  for (int v : Covered(f)) {
    if (c.mesh.positions[v].z() < 0.7f) continue;
    ++centre;
    centre_right += std::abs(f.Model()[v].params.ks - kShiny.ks) <= 0.1 * kShiny.ks;
  }
  ASSERT_GT(centre, 100);
  EXPECT_GE(centre_right, 0.9 * centre);
  // The rim's own lobe is not claimed where the photos do not show it: a rim vertex
  // called well determined has its own lobe within the determination threshold.
  int rim_claimed = 0, rim_wrong = 0;
  for (int v : Covered(f)) {
    if (c.mesh.positions[v].z() >= std::cos(65 * M_PI / 180)) continue;
    if (f.Model()[v].coverage != Coverage::kWellDetermined) continue;
    ++rim_claimed;
    rim_wrong += std::abs(f.Model()[v].params.ks - rim.ks) > 0.25 * rim.ks;
  }
  std::printf("rim vertices called well determined: %d, of them with ks off by > 25%%: %d\n", rim_claimed, rim_wrong);
  EXPECT_LE(rim_wrong, rim_claimed / 10);
}

// Two materials whose albedos differ by less than the albedo grouping once merged
// (0.09 RGB) and whose lobes are close (alpha 97 and 66, ks 0.20 and 0.15: MERL's delrin
// and neoprene rubber, as on the bunny): one or two lobe samples cost a vertex nearly the
// same under either, so the labels follow what every vertex's diffuse samples determine
// well, its albedo. Before the material held its albedo, a third of the sharper band took
// the broader lobe and the bunny's ks was within 10% on 61% / 81% of its vertices.
TEST(SharedLobes, CloseAlbedosWithSimilarLobesAreToldApartByTheAlbedo) {
  const PhongParams delrin = PhongParams::FromAlbedo({0.307, 0.256, 0.155}, 0.20, 97.0);
  const PhongParams rubber = PhongParams::FromAlbedo({0.258, 0.192, 0.109}, 0.15, 66.0);
  const Capture c = RenderCapture([&](const Eigen::Vector3f& p) { return p.y() > 0 ? delrin : rubber; }, 40, 0.005, 11);
  const Fitter f = FitAll(c, ReflectanceModel::kShared);
  Dump(f);
  ExpectSaneShared(f);
  const std::vector<int> covered = Covered(f);
  std::vector<int> lobed;  // covered vertices with a lobe sample, away from the band edge
  for (int v : covered)
    if (f.Model()[v].num_specular > 0 && std::abs(c.mesh.positions[v].y()) > 0.1f) lobed.push_back(v);
  ASSERT_GT(lobed.size(), 100u);
  auto right_labels = [&](const Fitter& g) {
    int right = 0;
    for (int v : lobed) {
      const double want = c.mesh.positions[v].y() > 0 ? delrin.shininess : rubber.shininess;
      right += std::abs(g.Model()[v].params.shininess - want) <= 0.1 * want;
    }
    return static_cast<double>(right) / lobed.size();
  };
  const KsScore s = ScoreKs(f.Model(), c.truth, lobed);
  std::printf("lobed %zu: right shininess %.3f, ks within 10%% %.3f, mean signed %.4f\n", lobed.size(), right_labels(f),
              s.within_10pct, s.mean_signed);
  EXPECT_GE(right_labels(f), 0.9);
  EXPECT_GE(s.within_10pct, 0.9);
  EXPECT_LT(std::abs(s.mean_signed), 0.03);
}

// A sample is the bilinear blend of the four pixels around the vertex's projection, and
// each pixel shows the normal of its own point of the surface: a sharp lobe is seen
// through their spread. At 160 pixels (the sphere's normal turns about 1 degree a pixel)
// a shininess-300 lobe read at the vertex normal alone looks broader and lower; read
// over the pixels it blends (ComputePixelFootprints), the material is found as rendered.
TEST(SharedLobes, EachSampleIsPredictedOverThePixelsItBlends) {
  const PhongParams sharp = PhongParams::FromAlbedo({0.3, 0.25, 0.2}, 0.4, 300.0);
  const Capture c = RenderCapture([&](const Eigen::Vector3f&) { return sharp; }, 40, 0.005, 14, 160);
  const Fitter f = FitAll(c, ReflectanceModel::kPerVertex);
  const std::vector<PixelFootprint> footprint = ComputePixelFootprints(f.GetMesh(), f.GetCamera(), f.Geometry());
  const FitterOptions o = Options(ReflectanceModel::kShared);
  SharedLobeFit at_pixels, at_vertex;
  const std::vector<VertexModel> with = FitSharedLobes(f.GetMesh(), f.Geometry(), f.Photos(), f.PerVertexModel(), o.fit,
                                                       o.shared, &at_pixels, nullptr, &footprint);
  const std::vector<VertexModel> without = FitSharedLobes(f.GetMesh(), f.Geometry(), f.Photos(), f.PerVertexModel(),
                                                          o.fit, o.shared, &at_vertex, nullptr, nullptr);
  ASSERT_EQ(at_pixels.materials.size(), 1u);
  ASSERT_EQ(at_vertex.materials.size(), 1u);
  std::vector<int> lobed;
  for (int v : Covered(f))
    if (with[v].num_specular > 0) lobed.push_back(v);
  ASSERT_GT(lobed.size(), 50u);
  const KsScore a = ScoreKs(with, c.truth, lobed), b = ScoreKs(without, c.truth, lobed);
  const double err_a = std::abs(at_pixels.materials[0].shininess - 300.0) / 300.0,
               err_b = std::abs(at_vertex.materials[0].shininess - 300.0) / 300.0;
  std::printf("over the pixels: shininess %.1f, ks %.4f, within 10%% %.3f, mean %.4f; at the vertex: shininess %.1f, "
              "ks %.4f, within 10%% %.3f, mean %.4f (%zu vertices)\n",
              at_pixels.materials[0].shininess, at_pixels.materials[0].ks, a.within_10pct, a.mean_signed,
              at_vertex.materials[0].shininess, at_vertex.materials[0].ks, b.within_10pct, b.mean_signed, lobed.size());
  EXPECT_LT(err_a, 0.05);
  EXPECT_LT(std::abs(a.mean_signed), 0.03);
  EXPECT_GE(a.within_10pct, 0.9);
  EXPECT_GT(err_b, 2 * err_a) << "the scene must be one where the pixels' spread of normals shows";
  // Every footprint is a partition of unity over normals of unit length.
  for (int v : lobed) {
    const PixelFootprint& fp = footprint[v];
    EXPECT_NEAR(fp.weight[0] + fp.weight[1] + fp.weight[2] + fp.weight[3], 1.0, 1e-5) << v;
    for (int t = 0; t < 4; ++t) EXPECT_NEAR(fp.normal[t].norm(), 1.0, 1e-4) << v;
  }
}

// A vertex with a single highlight sample: alone its ks and shininess are not separated
// (per-vertex, LobePresence.ASingleHighlightSampleKeepsItsLobe); through its material
// its lobe is kept, flagged present, and its ks finite, bounded and close to the truth.
TEST(SharedLobes, ASingleHighlightSampleTakesItsLobeFromTheMaterial) {
  const Capture c = RenderCapture([](const Eigen::Vector3f&) { return kShiny; }, 16, 0.005, 12);
  const Fitter f = FitAll(c, ReflectanceModel::kShared);
  ExpectSaneShared(f);
  std::vector<int> single;
  for (int v : Covered(f))
    if (f.Model()[v].num_specular == 1) single.push_back(v);
  ASSERT_GT(single.size(), 100u);
  int present = 0;
  for (int v : single) present += (f.Model()[v].determined & kLobePresent) != 0;
  const KsScore s = ScoreKs(f.Model(), c.truth, single);
  std::printf("single highlight sample: %zu vertices, lobe present %d, ks within 10%% %.3f, mean signed %.4f\n",
              single.size(), present, s.within_10pct, s.mean_signed);
  EXPECT_GE(present, 0.95 * single.size());
  EXPECT_GE(s.within_10pct, 0.9);
  EXPECT_LT(std::abs(s.mean_signed), 0.03);
}

// The sphere's rim, seen between 80 and 88 degrees from its normal, is sampled and
// fitted (not dropped, not inherited), its samples weighed by (cos view / cos 80)^2: its
// sigmas grow against the same fit at full weight, its albedo comes from its own
// samples, and no vertex the camera sees is left black.
TEST(SharedLobes, VerticesSeenAtGrazingAnglesAreFittedWithTheirWeight) {
  const Capture c = RenderCapture([](const Eigen::Vector3f&) { return kShiny; }, 24, 0.005, 13);
  const Fitter f = FitAll(c, ReflectanceModel::kShared);
  ExpectSaneShared(f);
  FitterOptions full = Options(ReflectanceModel::kShared);
  full.shared.grazing_view_deg = 89.9;  // every sample at full weight
  Fitter g(c.mesh, c.camera, full);
  for (std::size_t i = 0; i < c.photos.size(); ++i) g.AddSamples(g.SamplePhotoOnly(c.photos[i], c.lights[i]));
  g.FitAll();
  const double cos80 = std::cos(80 * M_PI / 180), cos88 = std::cos(88 * M_PI / 180);
  int rim = 0, rim_seen = 0, rim_fitted = 0, rim_albedo = 0, wider = 0, black = 0;
  for (int v = 0; v < c.mesh.NumVertices(); ++v) {
    const double ne = f.Geometry().normal_world[v].dot(f.Geometry().view_dir_world[v]);
    const VertexModel& m = f.Model()[v];
    if (f.Geometry().visible[v] && m.params.Albedo().maxCoeff() < 0.05) ++black;
    if (!(ne > cos88 + 0.005 && ne < cos80 - 0.005)) continue;
    ++rim;
    if (!f.Geometry().visible[v]) continue;
    ++rim_seen;
    if (m.num_usable == 0 || (m.determined & kAlbedoInherited)) continue;
    ++rim_fitted;
    rim_albedo += (m.params.Albedo() - kShiny.Albedo()).norm() < 0.05;
    wider += m.albedo_sigma.maxCoeff() > g.Model()[v].albedo_sigma.maxCoeff();
  }
  std::printf("rim (80-88 deg): %d vertices, %d seen, %d fitted, %d with albedo within 0.05, %d with wider sigmas\n", rim,
              rim_seen, rim_fitted, rim_albedo, wider);
  ASSERT_GT(rim, 50);
  ASSERT_GT(rim_seen, 20) << "beyond 80 degrees the sampler used to drop every vertex";
  EXPECT_GE(rim_fitted, 0.9 * rim_seen);
  EXPECT_GE(rim_albedo, 0.9 * rim_fitted);
  EXPECT_GE(wider, 0.9 * rim_fitted);
  EXPECT_EQ(black, 0);
}

// Within a pixel of the silhouette the 2x2 read straddles the background; there the
// sampler reads the vertex from the pixels of its own surface alone (SamplerOptions::
// sample_rim): nearly every vertex the camera sees within max_view_deg is fitted, not
// inherited, and the rim vertices' albedo and ks are the truth's. Without the rim reads
// (as before) they inherit.
struct RimScore {
  int seen = 0;        // front-facing within max_view_deg (what the camera shows)
  int fitted = 0;      // of them, fitted from their own samples (not inherited)
  int rim = 0;         // of them, those the four-pixel read does not see (within a pixel of the silhouette)
  int rim_fitted = 0;  // of the rim, fitted
  int rim_albedo = 0;  // of the rim fitted, albedo within 0.03 of the truth
  int rim_ks = 0;      // of the rim fitted, ks within 10% of the truth
};

RimScore ScoreRim(const Capture& c, const Fitter& f) {
  SamplerOptions four_pixels = f.Options().sampler;
  four_pixels.sample_rim = false;
  const VertexGeometry old = ComputeVertexGeometry(c.mesh, c.camera, four_pixels);
  const double cos_max = std::cos(f.Options().sampler.max_view_deg * M_PI / 180);
  RimScore s;
  for (int v = 0; v < c.mesh.NumVertices(); ++v) {
    const Eigen::Vector3d n = c.mesh.normals[v].cast<double>();
    if (!(n.dot(c.camera.ViewDirWorld(c.mesh.positions[v].cast<double>())) > cos_max + 0.01)) continue;
    ++s.seen;
    const VertexModel& m = f.Model()[v];
    const bool fitted = m.num_usable > 0 && !(m.determined & kAlbedoInherited);
    s.fitted += fitted;
    if (old.visible[v]) continue;
    ++s.rim;
    if (!fitted) continue;
    ++s.rim_fitted;
    s.rim_albedo += (m.params.Albedo() - c.truth[v].Albedo()).norm() < 0.03;
    s.rim_ks += std::abs(m.params.ks - c.truth[v].ks) <= 0.1 * c.truth[v].ks;
  }
  std::printf("seen %d, fitted %d (%.1f%%); rim %d, fitted %d, albedo within 0.03 %d, ks within 10%% %d\n", s.seen,
              s.fitted, 100.0 * s.fitted / s.seen, s.rim, s.rim_fitted, s.rim_albedo, s.rim_ks);
  return s;
}

TEST(SharedLobes, TheRimIsFittedFromItsOwnPixels) {
  const Capture c = RenderCapture([](const Eigen::Vector3f&) { return kShiny; }, 24, 0.005, 23);
  const Fitter f = FitAll(c, ReflectanceModel::kShared);
  ExpectSaneShared(f);
  const RimScore s = ScoreRim(c, f);
  constexpr double kFittedShare = 0.98;  // of what the camera shows; the rim alone is a few percent
  ASSERT_GT(s.rim, 20);
  EXPECT_GE(s.fitted, kFittedShare * s.seen);
  EXPECT_GE(s.rim_fitted, 0.9 * s.rim);
  EXPECT_GE(s.rim_albedo, 0.9 * s.rim_fitted);
  EXPECT_GE(s.rim_ks, 0.9 * s.rim_fitted);
  // The four-pixel read alone (the rim inherited) fails the same test.
  FitterOptions old = Options(ReflectanceModel::kShared);
  old.sampler.sample_rim = false;
  Fitter g(c.mesh, c.camera, old);
  for (std::size_t i = 0; i < c.photos.size(); ++i) g.AddSamples(g.SamplePhotoOnly(c.photos[i], c.lights[i]));
  g.FitAll();
  const RimScore t = ScoreRim(c, g);
  EXPECT_LT(t.fitted, s.fitted);
  EXPECT_EQ(t.rim_fitted, 0);
}

// The shared stage reads whichever backend fitted the per-vertex model and the samples
// it keeps: over the vectorised float backend (its half-float sample store) it agrees with
// the double CPU reference within the store's rounding.
TEST(SharedLobes, TheVectorisedBackendAgreesWithTheReference) {
  const PhongParams broad = PhongParams::FromAlbedo({0.3, 0.3, 0.3}, 0.3, 25.0);
  const Capture c = RenderCapture([&](const Eigen::Vector3f& p) { return p.y() > 0 ? kShiny : broad; }, 24, 0.005, 9);
  const Fitter ref = FitAll(c, ReflectanceModel::kShared);
  auto simd = CreateCpuSimdBackend();
  const Fitter fast = testing::FitAllOver(c, simd.get());
  testing::ExpectMaterialsAgree(fast, ref);
  const testing::BackendAgreement a = testing::AgreeOnCovered(fast, ref);
  ASSERT_GT(a.compared, 500);
  EXPECT_GE(a.agree, 0.97 * a.compared) << a.agree << " of " << a.compared << " covered vertices agree";
}

// A solver that runs the CPU reference's solves in batches (as a backend's kernel is
// handed them), counting the jobs.
class BatchedCpuSolver : public SharedLobeSolver {
 public:
  std::vector<SharedSolveResult> Solve(const std::vector<const std::vector<LobeSample>*>& lists,
                                       const std::vector<SharedSolveJob>& jobs, const FitOptions& fit,
                                       int irls_iterations) override {
    num_jobs += jobs.size();
    ++num_batches;
    return SolveSharedJobs(lists, jobs, fit, irls_iterations);
  }
  std::size_t num_jobs = 0, num_batches = 0;
};

// With a solver the shared stage hands it every evidence vertex under every material and
// every sampled vertex's final solve; given the same solves it gives the same model bit
// for bit (what a backend's kernel changes is only its own arithmetic).
TEST(SharedLobes, TheBatchedSolvesGiveTheSameModel) {
  const PhongParams broad = PhongParams::FromAlbedo({0.3, 0.3, 0.3}, 0.3, 25.0);
  const Capture c = RenderCapture([&](const Eigen::Vector3f& p) { return p.y() > 0 ? kShiny : broad; }, 24, 0.005, 9);
  const Fitter f = FitAll(c, ReflectanceModel::kPerVertex);
  const std::vector<PixelFootprint> footprint = ComputePixelFootprints(f.GetMesh(), f.GetCamera(), f.Geometry());
  const FitterOptions o = Options(ReflectanceModel::kShared);
  SharedLobeFit a, b;
  const std::vector<VertexModel> direct =
      FitSharedLobes(f.GetMesh(), f.Geometry(), f.Photos(), f.PerVertexModel(), o.fit, o.shared, &a, nullptr, &footprint);
  BatchedCpuSolver solver;
  const std::vector<VertexModel> batched = FitSharedLobes(f.GetMesh(), f.Geometry(), f.Photos(), f.PerVertexModel(),
                                                          o.fit, o.shared, &b, nullptr, &footprint, &solver);
  ASSERT_GE(a.materials.size(), 2u);
  int sampled = 0;
  for (int v = 0; v < f.GetMesh().NumVertices(); ++v) {
    sampled += direct[v].num_usable > 0;
    EXPECT_EQ(batched[v].params.Albedo(), direct[v].params.Albedo()) << v;
    EXPECT_EQ(batched[v].params.ks, direct[v].params.ks) << v;
    EXPECT_EQ(batched[v].ks_sigma, direct[v].ks_sigma) << v;
    EXPECT_EQ(batched[v].determined, direct[v].determined) << v;
    EXPECT_EQ(batched[v].coverage, direct[v].coverage) << v;
    EXPECT_EQ(b.material[v], a.material[v]) << v;
    EXPECT_EQ(b.sums[v].h33, a.sums[v].h33) << v;
    EXPECT_EQ(b.sums[v].sigma2, a.sums[v].sigma2) << v;
  }
  EXPECT_GE(solver.num_jobs, a.num_evidence_vertices * a.materials.size() + sampled);
  EXPECT_GE(solver.num_batches, 2u);
}

// The neighbour lists against a set of edges built face by face (a degenerate and an
// out-of-range face among them are skipped), and a stop asked for ends the build.
TEST(SharedLobes, VertexNeighboursListEachEdgeOnceAndStopWhenAsked) {
  Mesh mesh = MakeConcaveRelief(40, 1.0);
  mesh.faces.push_back(Eigen::Vector3i(3, 3, 7));
  mesh.faces.push_back(Eigen::Vector3i(5, mesh.NumVertices(), 9));
  const int n = mesh.NumVertices();
  std::vector<std::set<int>> want(n);
  for (const auto& f : mesh.faces)
    for (int k = 0; k < 3; ++k) {
      const int a = f[k], b = f[(k + 1) % 3];
      if (a < 0 || b < 0 || a >= n || b >= n || a == b) continue;
      want[a].insert(b);
      want[b].insert(a);
    }
  const std::vector<std::vector<int>> nb = VertexNeighbours(mesh);
  ASSERT_EQ(static_cast<int>(nb.size()), n);
  for (int v = 0; v < n; ++v)
    EXPECT_EQ(nb[v], std::vector<int>(want[v].begin(), want[v].end())) << "vertex " << v;
  int asked = 0;
  EXPECT_THROW(VertexNeighbours(mesh, [&] { return ++asked >= 2; }), Interrupted);
  EXPECT_EQ(asked, 2);
  EXPECT_EQ(VertexNeighbours(mesh, [] { return false; }), nb);
}

TEST(SharedLobes, NamesAndOptions) {
  for (ReflectanceModel m : {ReflectanceModel::kPerVertex, ReflectanceModel::kShared})
    EXPECT_EQ(ParseReflectanceModel(ReflectanceModelName(m)), m);
  EXPECT_FALSE(ParseReflectanceModel("shared-lobes").has_value());
  SharedLobeOptions o;
  EXPECT_NO_THROW(o.Check());
  o.ladder_size = 2;
  EXPECT_THROW(o.Check(), InputError);
  o = SharedLobeOptions{};
  o.ladder_min = 0.5;
  EXPECT_THROW(o.Check(), InputError);
  o = SharedLobeOptions{};
  o.min_heldout_gain = std::nan("");
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace
}  // namespace glint
