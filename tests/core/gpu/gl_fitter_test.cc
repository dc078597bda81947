// CPU and GL backends on identical inputs. Runs wherever an EGL context can be made
// (Mesa llvmpipe on CPU-only machines); elsewhere every test reports a skip with the
// reason, never a pass.
#include "core/gpu/gl_fitter.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "core/fit/robust_fit.h"
#include "core/fit/sampler.h"
#include "core/photo/photo.h"
#include "core/sim/simulator.h"
#include "core/sim/synthetic_samples.h"
#include "tests/core/fit/near_lamp_scene.h"
#include "tests/core/fit/parity_scenes.h"

namespace glint::gpu {
namespace {

GlFitter* Gl() {
  static std::string why;
  static std::unique_ptr<GlFitter> f = GlFitter::Create(&why);
  if (!f) std::cerr << "no GL context: " << why << "\n";
  return f.get();
}

#define REQUIRE_GL()                                                       \
  do {                                                                     \
    if (!Gl()) {                                                           \
      std::string why;                                                     \
      GlFitter::Create(&why);                                              \
      GTEST_SKIP() << "no OpenGL 4.5 context through EGL: " << why;        \
    }                                                                      \
  } while (false)

TEST(GlPhong, GlslFormulaEqualsTheCppOne) {
  REQUIRE_GL();
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(0, 1);
  std::vector<float> in;
  const float edge_re[] = {-1.f, 0.f, 1e-30f, 0.5f, 1.f, 1.0000001f};
  const float edge_alpha[] = {0.f, 1.f, 10.f, 1e4f, 1e6f};
  for (float re : edge_re)
    for (float a : edge_alpha) in.insert(in.end(), {0.5f, 0.3f, a, 0.7f, re, 1.2f});
  for (int i = 0; i < 2000; ++i)
    in.insert(in.end(), {u(rng), u(rng), 1 + 999 * u(rng) * u(rng), 2 * u(rng) - 0.5f, 2 * u(rng) - 1, 2 * u(rng)});
  const std::vector<float> gl = Gl()->EvalPhong(in);
  ASSERT_EQ(gl.size(), in.size() / 6);
  for (std::size_t i = 0; i < gl.size(); ++i) {
    const float* c = &in[6 * i];
    const float cpu = PhongChannel<float>(c[0], c[1], c[2], c[3], c[4], c[5]);
    ASSERT_TRUE(std::isfinite(gl[i])) << "case " << i;
    EXPECT_NEAR(gl[i], cpu, 2e-5f * std::max(1.f, std::abs(cpu))) << "case " << i << " re " << c[4] << " alpha " << c[2];
  }
}

using glint::testing::ParityCase;

// The six scenes this test was written for (the vectorised CPU test runs all nine).
std::vector<ParityCase> Cases() {
  return glint::testing::ParityCases({"sphere", "bumpy_shadowed", "saturated", "heavy_noise", "two_photos", "black_mirrorish"});
}

// Stated tolerance (docs/performance.md, "GPU path"): discrete decisions (coverage class, lobe kept
// or removed as insignificant) agree on >= 98% of visible vertices (float rounding can
// move a vertex across a threshold); where they agree, per parameter:
// |albedo| <= 2e-3 + 1% where the albedo is determined, |ks| <= max(5e-3 + 2%,
// 1.5 sigma) where both say ks is determined, |ln shininess| <= max(0.05, 1.5 sigma)
// where both say the shininess is (in a flat valley of the cost, float and double
// stop at different points within the parameter's own uncertainty).
TEST(GlFit, ParityWithTheCpuReference) {
  REQUIRE_GL();
  for (const ParityCase& c : Cases()) {
    SCOPED_TRACE(c.name);
    const SimulatedCapture cap = Simulate(c.scene);
    const SamplerOptions so;
    Mesh mesh = cap.mesh;
    const VertexGeometry geom = ComputeVertexGeometry(mesh, cap.camera, so);
    std::vector<PhotoSamples> photos;
    for (const auto& p : cap.photos) {
      PhotoSamples ps = SamplePhoto(mesh, cap.camera, geom, PhotoFromImage(p.image, {}, p.light.photo_path), p.light, so);
      QuantizeToHalf(&ps);
      photos.push_back(std::move(ps));
    }
    const FitOptions fo;
    Gl()->SetGeometry(geom);
    Gl()->AddPhotos(photos, 0);
    const std::vector<VertexModel> gl = Gl()->Fit(geom, photos, fo, false, fo.max_cycles);
    int compared = 0, class_mismatch = 0;
    std::vector<VertexSample> vs;
    for (int v = 0; v < mesh.NumVertices(); ++v) {
      if (!geom.visible[v]) continue;
      GatherVertexSamples(geom, photos, v, &vs);
      const VertexModel cpu = FitVertexRobust(vs, fo, nullptr, fo.max_cycles);
      const VertexModel& g = gl[v];
      ++compared;
      ASSERT_TRUE(g.params.Albedo().allFinite() && std::isfinite(g.params.ks) && std::isfinite(g.params.shininess));
      const bool same_decisions = cpu.coverage == g.coverage && (cpu.params.ks > 0) == (g.params.ks > 0);
      class_mismatch += !same_decisions;
      if (!same_decisions || !(cpu.determined & kAlbedoDetermined)) continue;
      EXPECT_LT((cpu.params.Albedo() - g.params.Albedo()).cwiseAbs().maxCoeff(), 2e-3 + 0.01 * cpu.params.kd)
          << "vertex " << v;
      if (cpu.determined & g.determined & kKsDetermined)
        EXPECT_LT(std::abs(cpu.params.ks - g.params.ks), std::max(5e-3 + 0.02 * cpu.params.ks, 1.5 * cpu.ks_sigma))
            << "vertex " << v << " cpu ks " << cpu.params.ks << " +- " << cpu.ks_sigma << " alpha " << cpu.params.shininess
            << " cost " << cpu.cost << " it " << cpu.iterations << " | gl ks " << g.params.ks << " +- " << g.ks_sigma
            << " alpha " << g.params.shininess << " cost " << g.cost << " it " << g.iterations;
      if ((cpu.determined & kShininessDetermined) && (g.determined & kShininessDetermined))
        EXPECT_LT(std::abs(std::log(cpu.params.shininess / g.params.shininess)),
                  std::max(0.05, 1.5 * cpu.log_shininess_sigma))
            << "vertex " << v;
    }
    ASSERT_GT(compared, 300);
    EXPECT_LE(class_mismatch, compared / 50) << class_mismatch << " of " << compared << " decisions differ";
    std::cout << c.name << ": " << compared << " vertices, " << class_mismatch << " differing decisions\n";
  }
}

// Near lamps: the shader takes each vertex's direction to the lamp and the 1/d^2
// falloff from its position. Against the double reference on the simulated near-lamp
// capture (NearLampParityScene: 120 lamps on a dome of radius 2.5 around a unit sphere), half-quantised
// inputs for both; the tolerance of ParityWithTheCpuReference.
TEST(GlFit, NearLampParityWithTheCpuReference) {
  REQUIRE_GL();
  const SimulatedCapture cap = Simulate(glint::testing::NearLampParityScene());
  const SamplerOptions so;
  const VertexGeometry geom = ComputeVertexGeometry(cap.mesh, cap.camera, so);
  std::vector<PhotoSamples> photos;
  for (const auto& p : cap.photos) {
    PhotoSamples ps =
        SamplePhoto(cap.mesh, cap.camera, geom, PhotoFromImage(p.image, {}, p.light.photo_path), p.light, so);
    ASSERT_TRUE(ps.IsNear());
    QuantizeToHalf(&ps);
    photos.push_back(std::move(ps));
  }
  const FitOptions fo;
  Gl()->SetGeometry(geom);
  Gl()->AddPhotos(photos, 0);
  const std::vector<VertexModel> gl = Gl()->Fit(geom, photos, fo, false, fo.max_cycles);
  int compared = 0, mismatch = 0, with_lobe = 0, lobe_compared = 0;
  double max_albedo = 0, max_ks = 0, max_log_shininess = 0;
  std::vector<VertexSample> vs;
  for (int v = 0; v < cap.mesh.NumVertices(); ++v) {
    if (!geom.visible[v]) continue;
    GatherVertexSamples(geom, photos, v, &vs);
    const VertexModel cpu = FitVertexRobust(vs, fo, nullptr, fo.max_cycles);
    const VertexModel& g = gl[v];
    ++compared;
    ASSERT_TRUE(g.params.Albedo().allFinite() && std::isfinite(g.params.ks) && std::isfinite(g.params.shininess));
    const bool same = cpu.coverage == g.coverage && (cpu.params.ks > 0) == (g.params.ks > 0);
    mismatch += !same;
    with_lobe += same && cpu.params.ks > 0;
    if (!same || !(cpu.determined & kAlbedoDetermined)) continue;
    const double da = (cpu.params.Albedo() - g.params.Albedo()).cwiseAbs().maxCoeff();
    max_albedo = std::max(max_albedo, da);
    EXPECT_LT(da, 2e-3 + 0.01 * cpu.params.kd) << "vertex " << v;
    if (cpu.determined & g.determined & kKsDetermined) {
      const double dk = std::abs(cpu.params.ks - g.params.ks);
      max_ks = std::max(max_ks, dk);
      ++lobe_compared;
      EXPECT_LT(dk, std::max(5e-3 + 0.02 * cpu.params.ks, 1.5 * cpu.ks_sigma)) << "vertex " << v;
    }
    if (cpu.determined & g.determined & kShininessDetermined) {
      const double ds = std::abs(std::log(cpu.params.shininess / g.params.shininess));
      max_log_shininess = std::max(max_log_shininess, ds);
      EXPECT_LT(ds, std::max(0.05, 1.5 * cpu.log_shininess_sigma)) << "vertex " << v;
    }
  }
  ASSERT_GT(compared, 200);
  EXPECT_LE(mismatch, compared / 50) << mismatch << " of " << compared << " decisions differ";
  EXPECT_GT(with_lobe, 100);
  EXPECT_GE(lobe_compared, 5);
  std::printf("| gl (%s) | %d | %d | %d | %.2e | %d | %.2e | %.2e |\n", Gl()->Description().c_str(), compared,
              mismatch, with_lobe, max_albedo, lobe_compared, max_ks, max_log_shininess);
}

TEST(GlFit, IncrementalWarmStartMatchesAFullFit) {
  REQUIRE_GL();
  const SimulatedCapture cap = Simulate(glint::testing::ParityBaseScene());
  const SamplerOptions so;
  const VertexGeometry geom = ComputeVertexGeometry(cap.mesh, cap.camera, so);
  std::vector<PhotoSamples> photos;
  const FitOptions fo;
  Gl()->SetGeometry(geom);
  std::vector<VertexModel> inc;
  for (const auto& p : cap.photos) {
    PhotoSamples ps = SamplePhoto(cap.mesh, cap.camera, geom, PhotoFromImage(p.image, {}, p.light.photo_path), p.light, so);
    QuantizeToHalf(&ps);
    photos.push_back(std::move(ps));
    Gl()->AddPhotos(photos, photos.size() - 1);
    inc = Gl()->Fit(geom, photos, fo, /*warm=*/true, 4);  // bounded steps per photo
  }
  EXPECT_EQ(Gl()->NumPhotos(), static_cast<int>(cap.photos.size()));
  inc = Gl()->Fit(geom, photos, fo, true, fo.max_cycles);  // converge
  const std::vector<VertexModel> full = Gl()->Fit(geom, photos, fo, false, fo.max_cycles);
  int compared = 0, differ = 0;
  for (int v = 0; v < cap.mesh.NumVertices(); ++v) {
    if (!(full[v].determined & kAlbedoDetermined)) continue;
    ++compared;
    differ += (inc[v].params.Albedo() - full[v].params.Albedo()).norm() > 3e-3 ||
              std::abs(inc[v].params.ks - full[v].params.ks) > 5e-3;
  }
  ASSERT_GT(compared, 300);
  EXPECT_LE(differ, compared / 50);
}


// Past the GPU sample budget every dispatch streams vertex chunks (here 256 of the
// 1000 vertices, read from a spilled store): the same fit as the resident store.
TEST(GlFit, StreamedChunksEqualTheResidentStore) {
  REQUIRE_GL();
  const SyntheticSamples s = MakeSyntheticSamples(1000, 40, 11);
  SampleStoreOptions so;
  so.spill = SpillPolicy::kAlways;
  so.chunk_bytes = 16 * 40 * 64;
  SampleStore spilled(so);
  spilled.Reset(1000);
  for (const auto& p : s.photos) spilled.Append(p);
  const FitOptions fo;
  GlFitter* gl = Gl();  // one context per thread: resident and streamed in turn
  std::vector<PhotoSamples> first(s.photos.begin(), s.photos.begin() + 30);
  gl->SetGeometry(s.geometry);
  gl->AddPhotos(first, 0);
  EXPECT_FALSE(gl->Streamed());
  const std::vector<VertexModel> resident30 = gl->Fit(s.geometry, fo, false, fo.max_cycles);
  gl->AddPhotos(s.photos, 30);
  const std::vector<VertexModel> resident40 = gl->Fit(s.geometry, fo, true, 4);
  const std::size_t budget = gl->SampleBudgetBytes();
  gl->SetSampleBudgetBytes(256 * 40 * kBytesPerSample);
  gl->SetGeometry(s.geometry);
  // The spilled store with only its first 30 photos: a second store of the same photos.
  SampleStore spilled30(so);
  spilled30.Reset(1000);
  for (int p = 0; p < 30; ++p) spilled30.Append(s.photos[p]);
  gl->AddPhotos(spilled30, 0);
  EXPECT_TRUE(gl->Streamed());
  const std::vector<VertexModel> streamed30 = gl->Fit(s.geometry, fo, false, fo.max_cycles);
  gl->AddPhotos(spilled, 0);  // another store: every photo anew, the state kept
  EXPECT_EQ(gl->ChunkVertices(), 256);
  const std::vector<VertexModel> streamed40 = gl->Fit(s.geometry, fo, true, 4);
  gl->SetSampleBudgetBytes(budget);
  gl->SetGeometry(VertexGeometry{});
  auto expect_equal = [&](const std::vector<VertexModel>& a, const std::vector<VertexModel>& b) {
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t v = 0; v < a.size(); ++v) {
      ASSERT_EQ(a[v].params.kd, b[v].params.kd) << v;
      ASSERT_EQ(a[v].params.ks, b[v].params.ks) << v;
      ASSERT_EQ(a[v].params.shininess, b[v].params.shininess) << v;
      ASSERT_EQ(a[v].cost, b[v].cost) << v;
      ASSERT_EQ(a[v].determined, b[v].determined) << v;
    }
  };
  expect_equal(resident30, streamed30);
  expect_equal(resident40, streamed40);
}

}  // namespace
}  // namespace glint::gpu
