// Near lamps in the fit: photos simulated under point lamps close to the object
// (core/sim's light_falloff effect), sampled with the lamps' positions (per-vertex
// direction and 1/d^2 falloff) and fitted, against the same photos fitted as if the
// lamps were distant.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/fit/fitter.h"
#include "core/fit/robust_fit.h"
#include "core/fit/sample_store.h"
#include "core/fit/simd_fitter.h"
#include "core/photo/photo.h"
#include "core/sim/simulator.h"
#include "core/util/error.h"
#include "tests/core/fit/near_lamp_scene.h"
#include "tests/core/fit/simd_isa_test.h"

namespace glint {
namespace {

const PhongParams kTruth = testing::kNearLampTruth;

Scene NearLampScene() { return testing::NearLampScene(); }

const SimulatedCapture& Capture() {
  static const SimulatedCapture cap = Simulate(NearLampScene());
  return cap;
}

struct Errors {
  int vertices = 0;               // vertices whose albedo is determined
  double albedo_mean = 0;         // mean |fitted kd / true kd - 1| over them
  double albedo_bias = 0;         // mean (fitted kd / true kd - 1)
  int lobe_vertices = 0;          // vertices whose ks and shininess are determined
  double ks_mean = 0;             // mean |fitted ks - true ks| over them
  double log_shininess_mean = 0;  // mean |ln fitted - ln true|
};

// Fits the capture's photos with their lights as given, or (distant) with each lamp
// taken for a distant light along its direction from the object's centre.
Errors FitCapture(bool distant) {
  const SimulatedCapture& cap = Capture();
  FitterOptions fo;
  fo.sampler.shadow.resolution = 256;
  Fitter fitter(cap.mesh, cap.camera, fo);
  for (const SimulatedPhoto& p : cap.photos) {
    LightSpec light = p.light;
    EXPECT_TRUE(light.IsNear());
    if (distant) light.position_world.reset();
    fitter.AddSamples(fitter.SamplePhotoOnly(PhotoFromImage(p.image, {}, light.photo_path), light));
  }
  fitter.FitAll();
  Errors e;
  for (const VertexModel& m : fitter.Model()) {
    if (!m.fitted || !(m.determined & kAlbedoDetermined)) continue;
    const double r = m.params.kd / kTruth.kd - 1.0;
    e.albedo_mean += std::abs(r);
    e.albedo_bias += r;
    ++e.vertices;
    if ((m.determined & kKsDetermined) && (m.determined & kShininessDetermined)) {
      e.ks_mean += std::abs(m.params.ks - kTruth.ks);
      e.log_shininess_mean += std::abs(std::log(m.params.shininess / kTruth.shininess));
      ++e.lobe_vertices;
    }
  }
  if (e.vertices > 0) {
    e.albedo_mean /= e.vertices;
    e.albedo_bias /= e.vertices;
  }
  if (e.lobe_vertices > 0) {
    e.ks_mean /= e.lobe_vertices;
    e.log_shininess_mean /= e.lobe_vertices;
  }
  return e;
}

TEST(NearLamps, SimulatedPhotosSayWhereTheLampIs) {
  const SimulatedCapture& cap = Capture();
  ASSERT_EQ(cap.photos.size(), 40u);
  for (const SimulatedPhoto& p : cap.photos) {
    ASSERT_TRUE(p.light.IsNear());
    EXPECT_NEAR(p.light.reference_distance, 2.5, 1e-6);
    EXPECT_NEAR(p.light.position_world->norm(), 2.5, 1e-6) << "on the dome around the sphere's centre";
  }
}

TEST(NearLamps, SamplerGivesEachVertexItsDirectionAndFalloff) {
  const SimulatedCapture& cap = Capture();
  const SamplerOptions so;
  const VertexGeometry geom = ComputeVertexGeometry(cap.mesh, cap.camera, so);
  const SimulatedPhoto& p = cap.photos[7];
  const PhotoSamples ps = SamplePhoto(cap.mesh, cap.camera, geom, PhotoFromImage(p.image, {}, "p"), p.light, so);
  ASSERT_TRUE(ps.IsNear());
  const Eigen::Vector3d lamp = *p.light.position_world;
  double lo = 1e9, hi = 0;
  for (int v = 0; v < cap.mesh.NumVertices(); ++v) {
    const Eigen::Vector3d x = cap.mesh.positions[v].cast<double>();
    const double d = (lamp - x).norm();
    EXPECT_LT((ps.LightDirAt(v) - (lamp - x) / d).norm(), 1e-6) << v;
    EXPECT_NEAR(ps.LightRgbAt(v).x(), p.light.Rgb().x() * (2.5 / d) * (2.5 / d), 1e-5) << v;
    lo = std::min(lo, static_cast<double>(ps.near_falloff[v]));
    hi = std::max(hi, static_cast<double>(ps.near_falloff[v]));
  }
  EXPECT_NEAR(hi, (2.5 / 1.5) * (2.5 / 1.5), 0.05);  // the vertex nearest the lamp
  EXPECT_NEAR(lo, (2.5 / 3.5) * (2.5 / 3.5), 0.02);  // the farthest

  // The same light taken as distant: one direction, no falloff.
  LightSpec distant = p.light;
  distant.position_world.reset();
  const PhotoSamples pd = SamplePhoto(cap.mesh, cap.camera, geom, PhotoFromImage(p.image, {}, "p"), distant, so);
  EXPECT_FALSE(pd.IsNear());
  EXPECT_EQ(pd.LightDirAt(3), pd.light_dir_world);
}

// The figure the docs quote (docs/lights.md): the near-lamp fit recovers the albedo
// where the distant-light fit of the same photos is biased by the falloff. (The 40
// spiral lights are too sparse to determine the lobe at any vertex: no lobe figures.)
TEST(NearLamps, NearLampFitIsUnbiasedWhereTheDistantFitIsNot) {
  const Errors near_fit = FitCapture(false);
  const Errors distant_fit = FitCapture(true);
  std::printf("| fit | albedo vertices | mean abs kd error | mean kd error | lobe vertices | mean abs ks error | "
              "mean abs ln shininess error |\n|---|---|---|---|---|---|---|\n");
  for (const auto& [name, e] : {std::pair<const char*, Errors>{"near lamps", near_fit}, {"distant lights", distant_fit}})
    std::printf("| %s | %d | %.4f | %+.4f | %d | %.4f | %.4f |\n", name, e.vertices, e.albedo_mean, e.albedo_bias,
                e.lobe_vertices, e.ks_mean, e.log_shininess_mean);
  // Measured: near 242 vertices, mean |error| 1.4%, mean error +0.2%; distant: the
  // model cannot explain the falloff, so only 15 vertices come out determined, and
  // those 14% off (-12% on average).
  ASSERT_GT(near_fit.vertices, 150);
  ASSERT_GT(distant_fit.vertices, 5);
  EXPECT_LT(near_fit.albedo_mean, 0.03);
  EXPECT_LT(std::abs(near_fit.albedo_bias), 0.01);
  EXPECT_GT(near_fit.vertices, 3 * distant_fit.vertices);
  EXPECT_GT(distant_fit.albedo_mean, 4 * near_fit.albedo_mean);
  EXPECT_GT(std::abs(distant_fit.albedo_bias), 0.05);
}

// The compact store keeps a near lamp as its position: a store without vertex
// positions refuses the photo by name; with them, the decoded photo and the gathered
// samples carry the sampler's per-vertex light bit for bit.
TEST(NearLamps, TheCompactStoreKeepsANearLampAsItsPosition) {
  const SimulatedCapture& cap = Capture();
  const SamplerOptions so;
  const VertexGeometry geom = ComputeVertexGeometry(cap.mesh, cap.camera, so);
  ASSERT_EQ(geom.position_world.size(), cap.mesh.positions.size());
  const SimulatedPhoto& p = cap.photos[0];
  PhotoSamples ps =
      SamplePhoto(cap.mesh, cap.camera, geom, PhotoFromImage(p.image, {}, "photos/0000.png"), p.light, so);
  ASSERT_TRUE(ps.near_lamp.has_value());
  QuantizeSamplesToHalf(&ps);
  SampleStore bare;
  bare.Reset(cap.mesh.NumVertices());
  try {
    bare.Append(ps);
    FAIL() << "a near lamp's photo was stored without vertex positions";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("near lamp"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("photos/0000.png"), std::string::npos) << e.what();
  }
  EXPECT_EQ(bare.NumPhotos(), 0);

  SampleStore store;
  store.Reset(cap.mesh.NumVertices());
  store.SetVertexPositions(geom.position_world);
  store.Append(ps);
  ASSERT_TRUE(store.HasNearLamps());
  const PhotoSamples back = store.Decode(0);
  ASSERT_TRUE(back.IsNear());
  EXPECT_EQ(back.near_dir_world, ps.near_dir_world);
  EXPECT_EQ(back.near_falloff, ps.near_falloff);
  const std::vector<PhotoSamples> floats{ps};
  std::vector<VertexSample> want;
  SampleSet(store).ForEachVertex(geom, nullptr, [&](std::size_t v, const std::vector<VertexSample>& got) {
    std::vector<VertexSample> w;
    GatherVertexSamples(geom, floats, static_cast<int>(v), &w);
    ASSERT_EQ(got.size(), 1u);
    EXPECT_EQ(got[0].light_dir, w[0].light_dir) << v;
    EXPECT_EQ(got[0].light, w[0].light) << v;
    EXPECT_EQ(got[0].n_dot_l, w[0].n_dot_l) << v;
    EXPECT_EQ(got[0].r_dot_e, w[0].r_dot_e) << v;
    EXPECT_EQ(got[0].rgb, w[0].rgb) << v;
  });
  EXPECT_EQ(SampleSet(store).LightDirAt(0, 17), SampleSet(floats).LightDirAt(0, 17));
  EXPECT_EQ(SampleSet(store).LightRgbAt(0, 17), SampleSet(floats).LightRgbAt(0, 17));
}

// Parity of the cpu-simd kernels with the double reference (FitVertexRobust) on the
// near-lamp capture (NearLampParityScene: 120 lamps, 2562 vertices), half-quantised inputs for
// both. Tolerance as the distant-light parity test
// (simd_fitter_test.cc, docs/performance.md): decisions (coverage class, lobe kept)
// agree on >= 98% of the visible vertices; where they agree, albedo within
// 2e-3 + 1% of kd (determined albedo), ks within max(5e-3 + 2%, 1.5 sigma), ln
// shininess within max(0.05, 1.5 sigma) where both determine them.
struct NearParity {
  int compared = 0, mismatch = 0, with_lobe = 0, lobe_compared = 0;
  double max_albedo = 0, max_ks = 0, max_log_shininess = 0;
};

class NearLampSimd : public testing::SimdIsaTest {};

TEST_P(NearLampSimd, EqualsTheDoubleReference) {
  static const SimulatedCapture cap = Simulate(testing::NearLampParityScene());
  const SamplerOptions so;
  const VertexGeometry geom = ComputeVertexGeometry(cap.mesh, cap.camera, so);
  std::vector<PhotoSamples> photos;
  for (const SimulatedPhoto& p : cap.photos) {
    PhotoSamples ps =
        SamplePhoto(cap.mesh, cap.camera, geom, PhotoFromImage(p.image, {}, p.light.photo_path), p.light, so);
    ASSERT_TRUE(ps.IsNear());
    QuantizeSamplesToHalf(&ps);
    photos.push_back(std::move(ps));
  }
  const FitOptions fo;
  SimdFitter f(GetParam());
  f.SetGeometry(geom);
  f.AddPhotos(photos, 0);
  const std::vector<VertexModel> fast = f.Fit(geom, photos, fo, false, fo.max_cycles);
  NearParity r;
  std::vector<VertexSample> vs;
  for (int v = 0; v < cap.mesh.NumVertices(); ++v) {
    if (!geom.visible[v]) continue;
    GatherVertexSamples(geom, photos, v, &vs);
    const VertexModel ref = FitVertexRobust(vs, fo, nullptr, fo.max_cycles);
    const VertexModel& g = fast[v];
    ++r.compared;
    ASSERT_TRUE(g.params.Albedo().allFinite() && std::isfinite(g.params.ks) && std::isfinite(g.params.shininess)) << v;
    const bool same = ref.coverage == g.coverage && (ref.params.ks > 0) == (g.params.ks > 0);
    r.mismatch += !same;
    r.with_lobe += same && ref.params.ks > 0;
    if (!same || !(ref.determined & kAlbedoDetermined)) continue;
    const double da = (ref.params.Albedo() - g.params.Albedo()).cwiseAbs().maxCoeff();
    r.max_albedo = std::max(r.max_albedo, da);
    EXPECT_LT(da, std::max(2e-3 + 0.01 * ref.params.kd, 1.5 * ref.albedo_sigma.maxCoeff())) << "vertex " << v;
    if (ref.determined & g.determined & kKsDetermined) {
      const double dk = std::abs(ref.params.ks - g.params.ks);
      r.max_ks = std::max(r.max_ks, dk);
      ++r.lobe_compared;
      EXPECT_LT(dk, std::max(5e-3 + 0.02 * ref.params.ks, 1.5 * ref.ks_sigma)) << "vertex " << v;
    }
    if (ref.determined & g.determined & kShininessDetermined) {
      const double ds = std::abs(std::log(ref.params.shininess / g.params.shininess));
      r.max_log_shininess = std::max(r.max_log_shininess, ds);
      EXPECT_LT(ds, std::max(0.05, 1.5 * ref.log_shininess_sigma)) << "vertex " << v;
    }
  }
  ASSERT_GT(r.compared, 200);
  EXPECT_LE(r.mismatch, r.compared / 50) << r.mismatch << " of " << r.compared << " decisions differ";
  // The lobe term (scaled by the falloff) is fitted at many vertices, determined at some.
  EXPECT_GT(r.with_lobe, 100);
  EXPECT_GE(r.lobe_compared, 5) << "the capture should determine ks somewhere";
  std::printf("| cpu-simd %s | %d | %d | %d | %.2e | %d | %.2e | %.2e |\n", f.IsaName(), r.compared, r.mismatch,
              r.with_lobe, r.max_albedo, r.lobe_compared, r.max_ks, r.max_log_shininess);
}

INSTANTIATE_TEST_SUITE_P(Isas, NearLampSimd, ::testing::Values(SimdIsa::kSse2, SimdIsa::kAvx2, SimdIsa::kAvx512),
                         [](const ::testing::TestParamInfo<SimdIsa>& i) {
                           return std::string(NameOf(kSimdIsaNames, i.param));
                         });

// The Fitter on the cpu-simd backend takes near lamps (no refusal) and agrees with the
// cpu backend's fit of the same photos: the near-lamp fit's figures hold on it.
TEST(NearLamps, TheFitterOnCpuSimdFitsNearLamps) {
  const SimulatedCapture& cap = Capture();
  FitterOptions fo;
  fo.sampler.shadow.resolution = 256;
  Fitter cpu(cap.mesh, cap.camera, fo), simd(cap.mesh, cap.camera, fo);
  std::unique_ptr<FitBackend> backend = CreateCpuSimdBackend();
  simd.SetBackend(backend.get());
  for (const SimulatedPhoto& p : cap.photos) {
    const Photo photo = PhotoFromImage(p.image, {}, p.light.photo_path);
    cpu.AddSamples(cpu.SamplePhotoOnly(photo, p.light));
    simd.AddSamples(simd.SamplePhotoOnly(photo, p.light));
  }
  cpu.FitAll();
  simd.FitAll();
  int both = 0, either = 0;
  double bias = 0;
  for (int v = 0; v < cap.mesh.NumVertices(); ++v) {
    const VertexModel &a = cpu.Model()[v], &b = simd.Model()[v];
    const bool da = a.fitted && (a.determined & kAlbedoDetermined), db = b.fitted && (b.determined & kAlbedoDetermined);
    either += da || db;
    if (!da || !db) continue;
    ++both;
    EXPECT_NEAR(b.params.kd, a.params.kd, 2e-3 + 0.01 * a.params.kd) << v;
    bias += b.params.kd / kTruth.kd - 1.0;
  }
  ASSERT_GT(both, 150);
  EXPECT_GE(both, 0.95 * either);
  EXPECT_LT(std::abs(bias / both), 0.01) << "the cpu-simd near-lamp fit is unbiased too";
}

}  // namespace
}  // namespace glint
