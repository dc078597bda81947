// Tests of core/fit/fitter.h: photos rendered from a sphere with known parameters,
// added one at a time, against a batch fit; versioning; rejected photos.
#include "core/fit/fitter.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <set>
#include <string>

#include <opencv2/imgproc.hpp>

#include "core/fit/simd_fitter.h"
#include "core/render/renderer.h"
#include "core/sim/synthetic_samples.h"
#include "core/util/error.h"
#include "tests/core/fit/rendered_capture.h"
#include "tests/core/fit/synthetic_samples.h"
#include "tests/core/test_helpers.h"

namespace glint {
namespace {

using glint::testing::ExpectSane;
using glint::testing::MakeIcosphere;

const PhongParams kTruth = PhongParams::FromAlbedo({0.6, 0.4, 0.2}, 0.4, 40.0);

using Capture = glint::testing::RenderedCapture;
using glint::testing::PhotoOf;

// Small shadow maps keep the test fast (a convex sphere casts no shadow anyway).
FitterOptions Options() {
  FitterOptions o;
  o.sampler.shadow.resolution = 256;
  return o;
}

// A sphere under 36 lights spread over a 65 degree cone around the view axis.
const Capture& SphereCapture() {
  static const Capture capture = glint::testing::RenderSphereCapture(kTruth, 36, 65.0);
  return capture;
}

TEST(Fitter, IncrementalThenConvergeEqualsFitAll) {
  const Capture& c = SphereCapture();
  Fitter inc(c.mesh, c.camera, Options());
  EXPECT_EQ(inc.Version(), 0u);
  uint64_t version = inc.Version();
  for (std::size_t i = 0; i < c.photos.size(); ++i) {
    EXPECT_EQ(inc.AddPhoto(c.photos[i], c.lights[i]), static_cast<int>(i));
    EXPECT_GT(inc.Version(), version) << "every AddPhoto updates the model";
    version = inc.Version();
    EXPECT_EQ(inc.Photos().size(), i + 1);
  }
  inc.Converge();
  EXPECT_GT(inc.Version(), version);

  Fitter batch(c.mesh, c.camera, Options());
  for (std::size_t i = 0; i < c.photos.size(); ++i) batch.AddSamples(batch.SamplePhotoOnly(c.photos[i], c.lights[i]));
  EXPECT_EQ(batch.Version(), 0u) << "AddSamples does not refine";
  batch.FitAll();
  EXPECT_EQ(batch.Version(), 1u);

  const auto& a = inc.Model();
  const auto& b = batch.Model();
  ASSERT_EQ(a.size(), c.mesh.positions.size());
  ASSERT_EQ(b.size(), a.size());
  int compared = 0, well = 0;
  for (std::size_t v = 0; v < a.size(); ++v) {
    ExpectSane(a[v]);
    ExpectSane(b[v]);
    EXPECT_EQ(a[v].coverage, b[v].coverage) << "vertex " << v;
    EXPECT_EQ(a[v].determined, b[v].determined) << "vertex " << v;
    if (b[v].coverage == Coverage::kNone) continue;
    ++compared;
    EXPECT_NEAR(a[v].params.kd, b[v].params.kd, 1e-4) << v;
    EXPECT_LT((a[v].params.color - b[v].params.color).norm(), 1e-4) << v;
    EXPECT_NEAR(a[v].params.ks, b[v].params.ks, 1e-3) << v;
    EXPECT_NEAR(std::log(a[v].params.shininess), std::log(b[v].params.shininess), 1e-3) << v;
    if (b[v].coverage != Coverage::kWellDetermined) continue;
    ++well;
    // Rendered with the same model: the fit recovers it (normals interpolated across
    // faces make the data not exactly the vertex's own, hence the tolerances).
    EXPECT_NEAR(b[v].params.kd, kTruth.kd, 0.02 * kTruth.kd) << v;
    EXPECT_LT((b[v].params.color - kTruth.color).norm(), 0.02) << v;
  }
  EXPECT_GT(compared, 150);
  EXPECT_GT(well, 20);
}

bool SameModel(const VertexModel& a, const VertexModel& b) {
  return a.params.kd == b.params.kd && a.params.color == b.params.color && a.params.ks == b.params.ks &&
         a.params.shininess == b.params.shininess && a.albedo_sigma == b.albedo_sigma && a.ks_sigma == b.ks_sigma &&
         a.log_shininess_sigma == b.log_shininess_sigma && a.rms == b.rms && a.cost == b.cost &&
         a.determined == b.determined && a.coverage == b.coverage && a.iterations == b.iterations &&
         a.converged == b.converged && a.num_usable == b.num_usable && a.fitted == b.fitted;
}

// AddPhoto refits only the vertices the photo touches (a usable sample in it): those
// get exactly what refitting every vertex gives them, the others keep their model bit
// for bit. kUnconverged adds the vertices whose model has not converged.
TEST(Fitter, RefineScopesRefitTheTouchedOrUnconvergedVerticesOnly) {
  const Capture& c = SphereCapture();
  Fitter all(c.mesh, c.camera, Options()), part(c.mesh, c.camera, Options());
  const std::size_t last = c.photos.size() - 1;
  for (std::size_t i = 0; i < last; ++i) {
    PhotoSamples s = all.SamplePhotoOnly(c.photos[i], c.lights[i]);
    all.AddSamples(s);
    part.AddSamples(std::move(s));
  }
  all.Refine(2);
  part.Refine(2, RefineScope::kTouched);  // the first update refits every vertex anyway
  const int n = c.mesh.NumVertices();
  for (int v = 0; v < n; ++v) ASSERT_TRUE(SameModel(all.Model()[v], part.Model()[v])) << "vertex " << v;
  const std::vector<VertexModel> before = part.Model();
  const PhotoSamples s = all.SamplePhotoOnly(c.photos[last], c.lights[last]);
  all.AddSamples(s);
  part.AddSamples(s);
  all.Refine(2, RefineScope::kAll);
  part.Refine(2, RefineScope::kTouched);
  int touched = 0, untouched = 0;
  for (int v = 0; v < n; ++v) {
    const bool t = (s.flags[v] & kSampleUnusable) == 0;
    ASSERT_EQ(part.LastRefined()[v], t ? 1 : 0) << "vertex " << v;
    if (t) {
      ++touched;
      ASSERT_TRUE(SameModel(part.Model()[v], all.Model()[v])) << "touched vertex " << v;
    } else {
      ++untouched;
      ASSERT_TRUE(SameModel(part.Model()[v], before[v])) << "untouched vertex " << v;
    }
  }
  EXPECT_GT(touched, 100);
  EXPECT_GT(untouched, 20) << "the last light must leave part of the sphere unlit";
  // No new photo: kUnconverged refits exactly the visible vertices not converged.
  const std::vector<VertexModel> now = part.Model();
  part.Refine(2, RefineScope::kUnconverged);
  int refit = 0;
  for (int v = 0; v < n; ++v) {
    const bool want = !now[v].converged && part.GetMesh().valid[v] && part.Geometry().visible[v];
    ASSERT_EQ(part.LastRefined()[v], want ? 1 : 0) << "vertex " << v;
    refit += want;
    if (!want) ASSERT_TRUE(SameModel(part.Model()[v], now[v])) << "converged vertex " << v;
  }
  EXPECT_GT(refit, 0) << "2 steps leave some vertices unconverged";
}

TEST(Fitter, WrongPhotoSizeIsRejectedAndNothingIsAdded) {
  const Capture& c = SphereCapture();
  Fitter f(c.mesh, c.camera, Options());
  f.AddPhoto(c.photos[0], c.lights[0]);
  const uint64_t version = f.Version();
  const std::vector<VertexModel> before = f.Model();
  cv::Mat small;
  cv::resize(c.photos[1].rgb, small, cv::Size(63, 64));
  LightSpec l = c.lights[1];
  l.photo_path = "too_small.png";
  try {
    f.AddPhoto(PhotoOf(small), l);
    ADD_FAILURE() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("too_small.png"), std::string::npos) << e.what();
  }
  EXPECT_EQ(f.Photos().size(), 1u);
  EXPECT_EQ(f.Version(), version);
  for (std::size_t v = 0; v < before.size(); ++v) EXPECT_EQ(f.Model()[v].params.kd, before[v].params.kd);
  // A bad light is refused the same way.
  LightSpec below = c.lights[1];
  below.dir_rti = Eigen::Vector3d(0, 0.6, -0.8);
  EXPECT_THROW(f.AddPhoto(c.photos[1], below), InputError);
  EXPECT_EQ(f.Photos().size(), 1u);
  EXPECT_EQ(f.Version(), version);
  // And the fitter still works afterwards.
  EXPECT_EQ(f.AddPhoto(c.photos[1], c.lights[1]), 1);
}

TEST(Fitter, HiddenAndInvalidVerticesAreUndetermined) {
  const Capture& c = SphereCapture();
  Mesh mesh = c.mesh;
  mesh.valid[7] = 0;
  Fitter f(mesh, c.camera, Options());
  for (std::size_t i = 0; i < 4; ++i) f.AddPhoto(c.photos[i], c.lights[i]);
  for (int v = 0; v < mesh.NumVertices(); ++v) {
    const VertexModel& m = f.Model()[v];
    ExpectSane(m);
    if (!f.Geometry().visible[v] || v == 7) {
      EXPECT_EQ(m.coverage, Coverage::kNone) << v;
      EXPECT_EQ(m.determined, 0) << v;
    }
  }
  EXPECT_FALSE(f.Geometry().visible[7]);
}

TEST(Fitter, SeedMethodAndProgress) {
  const Capture& c = SphereCapture();
  FitterOptions o = Options();
  o.fit.method = FitMethod::kSeed;
  Fitter f(c.mesh, c.camera, o);
  std::set<std::string> stages;
  int last_done = -1, last_total = -1;
  f.SetProgress([&](const char* stage, int done, int total) {
    stages.insert(stage);
    last_done = done;
    last_total = total;
  });
  for (std::size_t i = 0; i < 12; ++i) f.AddPhoto(c.photos[i], c.lights[i]);
  f.FitAll();
  EXPECT_TRUE(stages.count("refine"));
  EXPECT_TRUE(stages.count("fit"));
  EXPECT_EQ(last_done, c.mesh.NumVertices());
  EXPECT_EQ(last_total, c.mesh.NumVertices());
  int fitted = 0;
  for (const auto& m : f.Model()) {
    ExpectSane(m, /*ks_capped=*/false);  // the seed method has no upper bound on ks
    fitted += m.coverage != Coverage::kNone;
  }
  EXPECT_GT(fitted, 100);
}

TEST(Fitter, RejectsBadConstruction) {
  const Capture& c = SphereCapture();
  Mesh no_normals = c.mesh;
  no_normals.normals.clear();
  EXPECT_THROW(Fitter(no_normals, c.camera, Options()), InputError);
  EXPECT_THROW(Fitter(Mesh(), c.camera, Options()), InputError);
  Camera bad = c.camera;
  bad.fx = -1;
  EXPECT_THROW(Fitter(c.mesh, bad, Options()), InputError);
  FitterOptions o = Options();
  o.incremental_steps = -1;
  EXPECT_THROW(Fitter(c.mesh, c.camera, o), InputError);
  o = Options();
  o.fit.loss_scale = 0;
  EXPECT_THROW(Fitter(c.mesh, c.camera, o), InputError);
}

TEST(Fitter, GivenGeometryIsUsedAsItIs) {
  const Capture& c = SphereCapture();
  VertexGeometry geom = ComputeVertexGeometry(c.mesh, c.camera, Options().sampler);
  // Mark every vertex hidden but one: only that one is fitted.
  int kept = -1;
  for (int v = 0; v < geom.NumVertices(); ++v) {
    if (geom.visible[v] && kept < 0) kept = v;
    else geom.visible[v] = 0;
  }
  ASSERT_GE(kept, 0);
  Fitter f(c.mesh, c.camera, geom, Options());
  EXPECT_EQ(f.Geometry().visible, geom.visible);
  for (std::size_t k = 0; k < c.photos.size(); ++k) f.AddSamples(f.SamplePhotoOnly(c.photos[k], c.lights[k]));
  f.FitAll();
  for (int v = 0; v < geom.NumVertices(); ++v)
    EXPECT_EQ(f.Model()[v].coverage != Coverage::kNone, v == kept) << v;
  VertexGeometry short_geom = geom;
  short_geom.visible.pop_back();
  EXPECT_THROW(Fitter(c.mesh, c.camera, short_geom, Options()), InputError);
}


// A Fitter over synthetic samples (no images): `n` vertices with the geometry of
// MakeSyntheticSamples and the sphere capture's camera.
std::unique_ptr<Fitter> SyntheticFitter(const SyntheticSamples& s, FitterOptions o) {
  Mesh mesh;
  for (int v = 0; v < s.geometry.NumVertices(); ++v) {
    mesh.positions.push_back(Eigen::Vector3f(0.f, 0.f, 0.f));
    mesh.normals.push_back(s.geometry.normal_world[v].cast<float>());
  }
  return std::make_unique<Fitter>(mesh, SphereCapture().camera, s.geometry, o);
}

// 1100 photos of a small mesh with a RAM budget of a tenth of its store: the spilled
// fit equals the fit with everything in RAM, bit for bit.
TEST(Fitter, ManyPhotosSpillPastTheRamBudgetWithTheSameResult) {
  const SyntheticSamples s = MakeSyntheticSamples(96, 1100, 5);
  FitterOptions spilled = Options(), ram = Options();
  spilled.store.ram_budget_bytes = 110 * 96 * 8;  // 110 of the 1100 photos
  spilled.store.chunk_bytes = 64 * 1024;
  ram.store.spill = SpillPolicy::kNever;
  auto simd_a = CreateCpuSimdBackend(), simd_b = CreateCpuSimdBackend();
  auto a = SyntheticFitter(s, spilled), b = SyntheticFitter(s, ram);
  a->SetBackend(simd_a.get());
  b->SetBackend(simd_b.get());
  for (const auto& p : s.photos) {
    a->AddSamples(p);
    b->AddSamples(p);
  }
  ASSERT_NE(a->Store(), nullptr);
  EXPECT_EQ(a->NumPhotos(), 1100);
  EXPECT_EQ(a->Store()->NumSpilled(), 990);
  EXPECT_LE(a->Store()->RamSampleBytes(), spilled.store.ram_budget_bytes);
  EXPECT_EQ(b->Store()->NumSpilled(), 0);
  EXPECT_TRUE(a->Photos().Floats() == nullptr) << "no float copy with a compact backend";
  a->FitAll();
  b->FitAll();
  int determined = 0;
  for (int v = 0; v < 96; ++v) {
    const VertexModel &ma = a->Model()[v], &mb = b->Model()[v];
    ASSERT_EQ(ma.params.kd, mb.params.kd) << v;
    ASSERT_EQ(ma.params.ks, mb.params.ks) << v;
    ASSERT_EQ(ma.params.shininess, mb.params.shininess) << v;
    ASSERT_EQ(ma.cost, mb.cost) << v;
    ASSERT_EQ(ma.determined, mb.determined) << v;
    determined += (ma.determined & kAlbedoDetermined) != 0;
    EXPECT_NEAR(ma.params.kd, s.truth[v].kd, 0.05 * s.truth[v].kd) << v;
  }
  EXPECT_EQ(determined, 96);
  // Removing a (spilled) photo keeps the rest and fits again.
  a->RemovePhoto(500);
  EXPECT_EQ(a->NumPhotos(), 1099);
  a->Converge();
  for (int v = 0; v < 96; ++v) EXPECT_NEAR(a->Model()[v].params.kd, s.truth[v].kd, 0.05 * s.truth[v].kd) << v;
}

// A photo the store cannot spill (here: the spill folder does not exist) is refused
// with the folder named; the fit keeps its photos and goes on working.
TEST(Fitter, AFailedSpillRefusesThePhotoAndKeepsTheFit) {
  const SyntheticSamples s = MakeSyntheticSamples(64, 12, 9);
  FitterOptions o = Options();
  o.store.ram_budget_bytes = 10 * 64 * 8;
  o.store.spill_dir = "/nonexistent/spill";
  auto simd = CreateCpuSimdBackend();
  auto f = SyntheticFitter(s, o);
  f->SetBackend(simd.get());
  for (int p = 0; p < 10; ++p) f->AddSamples(s.photos[p]);
  f->Refine(8);
  const std::vector<VertexModel> before = f->Model();
  const uint64_t version = f->Version();
  try {
    f->AddSamples(s.photos[10]);
    ADD_FAILURE() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/spill"), std::string::npos) << e.what();
  }
  EXPECT_EQ(f->NumPhotos(), 10);
  EXPECT_EQ(f->Version(), version);
  for (int v = 0; v < 64; ++v) EXPECT_EQ(f->Model()[v].params.kd, before[v].params.kd);
  f->Converge();
  EXPECT_GT(f->Version(), version);
  for (int v = 0; v < 64; ++v) EXPECT_TRUE(f->Model()[v].fitted);
}


// IncrementalUpdate::kLinearised with the cpu-simd backend (the default): after the
// first photos, AddPhoto moves most touched vertices by the linearised step (not
// converged until the background refit), the others by the verified fit; the
// background refit (kUnconverged) then converges every vertex, to the optimum the
// verified updates reach. RemovePhoto forgets the linearisations.
TEST(Fitter, LinearisedAddPhotoIsVerifiedByTheBackgroundRefit) {
  const Capture& c = SphereCapture();
  FitterOptions lo = Options(), vo = Options();
  EXPECT_EQ(lo.incremental, IncrementalUpdate::kLinearised);
  vo.incremental = IncrementalUpdate::kVerified;
  const std::unique_ptr<FitBackend> lb = CreateCpuSimdBackend(), vb = CreateCpuSimdBackend();
  Fitter lin(c.mesh, c.camera, lo), ver(c.mesh, c.camera, vo);
  lin.SetBackend(lb.get());
  ver.SetBackend(vb.get());
  const int n = c.mesh.NumVertices();
  int moved = 0;
  for (std::size_t i = 0; i < c.photos.size(); ++i) {
    lin.AddPhoto(c.photos[i], c.lights[i]);
    ver.AddPhoto(c.photos[i], c.lights[i]);
    EXPECT_EQ(ver.LastLinearised(), 0);
    if (i == 0) EXPECT_EQ(lin.LastLinearised(), 0) << "the first update refits every vertex";
    if (i >= 12) {
      const int touched = static_cast<int>(std::count(lin.LastRefined().begin(), lin.LastRefined().end(), 1));
      EXPECT_GE(lin.LastLinearised(), touched / 2) << "photo " << i;
      moved += lin.LastLinearised();
      int unconverged = 0;
      for (int v = 0; v < n; ++v) unconverged += lin.LastRefined()[v] && !lin.Model()[v].converged ? 1 : 0;
      EXPECT_GE(unconverged, lin.LastLinearised()) << "linearised models are not converged";
    }
    // The background, between photos (glintd's LiveFit).
    lin.Refine(lo.fit.max_cycles, RefineScope::kUnconverged);
    ver.Refine(vo.fit.max_cycles, RefineScope::kUnconverged);
  }
  EXPECT_GT(moved, 0);
  int compared = 0;
  for (int v = 0; v < n; ++v) {
    const VertexModel &a = lin.Model()[v], &b = ver.Model()[v];
    ASSERT_EQ(a.converged, b.converged) << v;
    if (!a.fitted || a.num_usable == 0) continue;
    ++compared;
    EXPECT_EQ(a.coverage, b.coverage) << v;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(a.params.Albedo()[k], b.params.Albedo()[k], 2e-3) << v;
    EXPECT_NEAR(a.params.ks, b.params.ks, 5e-3) << v;
  }
  EXPECT_GT(compared, 100);
  lin.RemovePhoto(0);
  lin.AddPhoto(c.photos[0], c.lights[0]);
  EXPECT_EQ(lin.LastLinearised(), 0) << "after RemovePhoto every vertex is refitted";
  lin.AddPhoto(c.photos[1], c.lights[1]);
  EXPECT_GT(lin.LastLinearised(), 0) << "the refit left new linearisations";
  FitterOptions bad = Options();
  bad.linearised.max_photos = 0;
  EXPECT_THROW(Fitter(c.mesh, c.camera, bad), InputError);
}

}  // namespace
}  // namespace glint
